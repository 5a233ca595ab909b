#!/usr/bin/env bash
# Runs every test of wmr-gym from a fresh clone: formatting and lints, then the Rust unit,
# acceptance and end-to-end tests, the Python client's tests (in .venv, and the Ray RLlib ones
# with gymnasium 1.2.2 in .venv-rllib). Prints each test runner's summary lines.
set -euo pipefail
cd "$(dirname "$0")/.."

# This run's own iceoryx2 namespace (root folder and file prefix, see server/src/ipc/mod.rs
# `namespace`): every server and client the tests start inherits it, so the tests can neither
# wedge nor be wedged by another run or a user's server. Removed when the run ends.
ns_dir="$(mktemp -d "${TMPDIR:-/tmp}/wmr-gym-test.XXXXXX")"
export WMR_GYM_IPC_ROOT="$ns_dir/iceoryx2"
export WMR_GYM_IPC_PREFIX="wmrt$$_"
trap 'rm -rf "$ns_dir"; rm -f /dev/shm/"$WMR_GYM_IPC_PREFIX"*' EXIT
echo "== iceoryx2 namespace of this run: root $WMR_GYM_IPC_ROOT, prefix $WMR_GYM_IPC_PREFIX"

echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings
echo "== cargo test"
# cargo's exit status decides; the log is only read for the summary (tests may print anything,
# error paths included)
cargo_status=0
cargo test --workspace --locked > target/cargo-test.log 2>&1 || cargo_status=$?
grep -E '^(test result|running)|panicked|^failures:' target/cargo-test.log || true
if [ "$cargo_status" -ne 0 ]; then
  echo "cargo test failed (exit $cargo_status):"
  tail -n 60 target/cargo-test.log
  exit 1
fi
passed=$(grep -oE '^test result: ok\. [0-9]+ passed' target/cargo-test.log | awk '{s+=$4} END {print s}')
echo "cargo: ${passed} passed, 0 failed"

echo "== python client (venv in .venv, reused when present)"
bash scripts/venv.sh
.venv/bin/python -m pytest client-py/tests perf -W error -q -p no:cacheprovider \
  --ignore=client-py/tests/rllib

# Ray RLlib (client-py/tests/rllib), and the client's Gymnasium-facing tests again at the
# oldest gymnasium it supports, 1.2.2 (what ray[rllib] pins), in .venv-rllib. The SB3 tests
# that only measure learning stay with the .venv run.
echo "== Ray RLlib and gymnasium 1.2.2 (venv in .venv-rllib, reused when present)"
started=$SECONDS
bash scripts/venv-rllib.sh
gym_tests=(vector/test_vector vector/test_episode_digest env/test_checkers env/test_goal_env env/test_rollouts
  env/test_success_and_residual env/test_lazy_plan baselines/test_baselines_faults
  benchmark/test_benchmark_fairness benchmark/test_benchmark_suites sb3/test_sb3_training)
.venv-rllib/bin/python -m pytest -W error -q -p no:cacheprovider client-py/tests/rllib \
  $(printf "client-py/tests/%s.py " "${gym_tests[@]}") \
  -k "not test_sac_learns_better_than_random and not test_her_with_the_dict_env"
echo "rllib and gymnasium 1.2.2 part: $((SECONDS - started)) s"
