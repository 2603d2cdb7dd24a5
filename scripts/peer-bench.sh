#!/usr/bin/env bash
# The solver race (a benchmark, not a test; CI does not run it): exports the QCQPs of the paper
# run and of the binding scenario, installs QOCO, DAQP and Clarabel from the Python registry in
# a virtual environment, and times every solver on the same problems (scripts/peer-bench.py).
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${PEER_VENV:-target/peer-venv}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q numpy scipy qoco daqp clarabel
cargo build --release -q -p hmpc
out=target/peer-bench
rm -rf "$out" && mkdir -p "$out"
for s in paper paper-binding; do
  target/release/hmpc simulate --scenario "scenarios/$s.toml" --controller mpc --quiet \
    --export-qcqp "$out/$s" > /dev/null
done
"$venv/bin/python" scripts/peer-bench.py "$out/paper" "$out/paper-binding"
