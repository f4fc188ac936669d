#!/usr/bin/env bash
# .clang-tidy over the sources tests/format_check.sh keeps formatted (clang-tidy 14, Debian 12),
# with the compile commands of BUILD_DIR; any finding fails. The older files are not in the
# list: the first run over the whole tree is the lead's (docs/report.md, "Build guards").
# Usage: tidy_check.sh BUILD_DIR
set -euo pipefail
build=$1
cd "$(dirname "$0")/.."
files=(core/src/colour_scale.cpp core/src/image.cpp core/src/subdivision.cpp core/src/surface_render.cpp
       core/src/report_html.cpp coordinator/progress.cpp idl/dds_security.cpp tests/dds_forger.cpp)
clang-tidy --quiet -p "$build" "${files[@]}" 2>&1 | grep -v "warnings generated" | tee "$build/tidy.log" || true
if grep -q "warning:\|error:" "$build/tidy.log"; then
  echo "tidy_check: findings above" >&2
  exit 1
fi
echo "tidy_check: ${#files[@]} files clean"
