#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test (unit and multi-process) with CTest; then
# the sanitizer stage (deploy/sanitize.sh: AddressSanitizer + UndefinedBehaviorSanitizer, then
# ThreadSanitizer) where it fits the 20-minute test budget.
# Usage: test.sh [--sanitize | --no-sanitize]
#   default: the sanitizer stage on 4 cores or more. On 2 cores it does not fit (docs/report.md,
#   "Build guards": 23.6 minutes for ASan + UBSan and TSan, after the 13 of the Release suite),
#   so it is left to `--sanitize` or `deploy/sanitize.sh`, and the run says so.
set -euo pipefail
cd "$(dirname "$0")/.."
sanitize=auto
case ${1:-} in
  --sanitize) sanitize=yes ;;
  --no-sanitize) sanitize=no ;;
  "") ;;
  *) echo "usage: $0 [--sanitize | --no-sanitize]" >&2; exit 2 ;;
esac
if [[ $sanitize == auto ]]; then
  if (( $(nproc) >= 4 )); then sanitize=yes; else sanitize=no; fi
  [[ $sanitize == no ]] && echo "test.sh: $(nproc) cores: the sanitizer stage does not fit the test budget;" \
    "run deploy/test.sh --sanitize or deploy/sanitize.sh for it"
fi
./deploy/install-deps.sh
./deploy/build.sh
# Tests run one at a time: each already uses every core through OpenMP.
ctest --test-dir build --output-on-failure --timeout 1200
if [[ $sanitize == yes ]]; then
  ./deploy/sanitize.sh all
fi
