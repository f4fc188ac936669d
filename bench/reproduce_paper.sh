#!/usr/bin/env bash
# Reproduces the paper's §6 experiments: builds, runs bench_paper, leaves CSV files and
# paper.md in out/paper (or the folder given).
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/build.sh >/dev/null
out=${1:-out/paper}
build/bench/bench_paper "$out"
echo "reproduce_paper: CSV files and paper.md in $out"
