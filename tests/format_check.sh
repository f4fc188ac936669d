#!/usr/bin/env bash
# Every C and C++ file git tracks is kept formatted by .clang-format (clang-format 14, Debian 12).
# Generated DDS code lives in the build folder and is never formatted.
set -euo pipefail
cd "$(dirname "$0")/.."
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files '*.h' '*.hpp' '*.c' '*.cpp')
else  # an unpacked source tarball: the project's own folders
  mapfile -t files < <(find bench coordinator core cyclone deploy idl tests worker \
                         -name '*.h' -o -name '*.hpp' -o -name '*.c' -o -name '*.cpp' | sort)
fi
if [[ ${#files[@]} -lt 100 ]]; then
  echo "format_check: only ${#files[@]} sources found; run it from the source tree" >&2
  exit 1
fi
clang-format --dry-run -Werror "${files[@]}"
echo "format_check: ${#files[@]} files formatted"
