#!/usr/bin/env bash
# .clang-tidy over sprayplan's own sources (clang-tidy 14, Debian 12) with BUILD_DIR's compile
# commands; any finding fails.
# Usage: tidy_check.sh BUILD_DIR [--all]
#   --all    every source of the project: the whole tree, about 10 minutes on two idle cores.
#   default  (CTest `clang_tidy`) the sources changed since tests/tidy_baseline, the commit at
#            which `--all` last found the whole tree clean, and the working tree's changes; a
#            changed header brings the source of the same name. Where the baseline is unknown
#            (no git, a shallow clone) it lints nothing and exits 77, which CTest shows as
#            skipped: the whole tree would not fit the test budget.
set -euo pipefail
build=$(cd "$1" && pwd)
mode=${2:-changed}
cd "$(dirname "$0")/.."
src=$(pwd)
[[ -f $build/compile_commands.json ]] || { echo "tidy_check: no $build/compile_commands.json" >&2; exit 1; }

# Sources of the project in the compile commands, not the generated DDS code in the build folder
# (which may sit inside the checkout: fastcdr's headers do not parse under clang).
mapfile -t all < <(python3 -c '
import json, sys
src, build = sys.argv[2] + "/", sys.argv[3] + "/"
seen = sorted({e["file"] for e in json.load(open(sys.argv[1])) if e["file"].startswith(src) and not e["file"].startswith(build)})
print("\n".join(seen))' "$build/compile_commands.json" "$src" "$build")

files=("${all[@]}")
if [[ $mode != --all ]]; then
  base=$(sed -n 's/^\([0-9a-f]\{40\}\).*/\1/p' tests/tidy_baseline 2>/dev/null | head -1)
  if [[ -n $base ]] && git cat-file -e "$base^{commit}" 2>/dev/null; then
    mapfile -t changed < <({ git diff --name-only "$base" -- ; git ls-files --others --exclude-standard; } | sort -u)
    files=()
    for f in "${all[@]}"; do
      rel=${f#"$src"/}
      stem=$(basename "${rel%.*}")
      for c in "${changed[@]}"; do
        if [[ $c == "$rel" || ( $c == *.h && $(basename "${c%.h}") == "$stem" ) ]]; then
          files+=("$f")
          break
        fi
      done
    done
    echo "tidy_check: ${#files[@]} of ${#all[@]} sources changed since the baseline ${base:0:12}"
  else
    echo "tidy_check: the baseline commit in tests/tidy_baseline is not in this checkout; run" \
         "tests/tidy_check.sh BUILD_DIR --all for the whole tree"
    exit 77
  fi
fi
if [[ ${#files[@]} -eq 0 ]]; then
  echo "tidy_check: nothing to lint"
  exit 0
fi

log=$build/tidy.log
: >"$log"
printf '%s\n' "${files[@]}" |
  xargs -P "$(nproc)" -n 1 sh -c 'clang-tidy --quiet -p "$0" "$1" >"$0/tidy.$(basename "$1").log" 2>&1 || true' "$build"
for f in "${files[@]}"; do
  grep -v "warnings generated" "$build/tidy.$(basename "$f").log" >>"$log" || true
  rm -f "$build/tidy.$(basename "$f").log"
done
if grep -q "warning:\|error:" "$log"; then
  cat "$log" >&2
  echo "tidy_check: findings above" >&2
  exit 1
fi
echo "tidy_check: ${#files[@]} sources clean"
if [[ $mode == --all ]] && git rev-parse HEAD >/dev/null 2>&1 && git diff --quiet HEAD 2>/dev/null; then
  echo "tidy_check: the whole tree at $(git rev-parse HEAD) is clean; record it with"
  echo "  git rev-parse HEAD > tests/tidy_baseline"
fi
