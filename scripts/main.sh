#!/usr/bin/env bash
# The main job of wmr-gym from a fresh clone: build the server and run the paper's experiments
# (Sec. V: eight cases, PI and STC), in the paper's reference mode and in the centre mode.
set -euo pipefail
cd "$(dirname "$0")/.."

cargo build --release --locked -p wmr-server
mkdir -p out
./target/release/wmr-server baseline --suite paper --controller both --reference paper --reference centre --trace out/traces | tee out/paper-suite.txt
echo "traces in out/traces, table in out/paper-suite.txt"
