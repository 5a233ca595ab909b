#!/usr/bin/env bash
# The main job of wmr-gym from a fresh clone: build everything, install the Python client into
# .venv, and run the paper's baseline benchmark (Sec. V: eight cases, PI and STC) through
# gymnasium and the server at the paper's 5 ms, with the shipped learned policy pretrained:sac
# beside PI and STC at its training period, 100 ms (the baselines run at both, so each row has
# one to compare with); then the same cases offline in both reference modes. Writes out/benchmark (table, episodes.csv/json, plots/*.png) and out/paper-suite.txt.
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/venv.sh
cargo build --release --locked -p wmr-server
mkdir -p out
.venv/bin/wmr-benchmark --suite paper --policy pi --policy stc --policy pretrained:sac --reference paper \
  --baseline-period 0.005 --out out/benchmark
./target/release/wmr-server baseline --suite paper --controller both --reference paper --reference centre \
  --trace out/traces | tee out/paper-suite.txt
echo "benchmark in out/benchmark (table.txt, episodes.csv, plots/), offline table in out/paper-suite.txt"
