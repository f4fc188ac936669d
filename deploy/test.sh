#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test (unit and multi-process) with CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
./deploy/build.sh
# Tests run one at a time: each already uses every core through OpenMP.
ctest --test-dir build --output-on-failure --timeout 1200
