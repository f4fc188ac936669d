#!/usr/bin/env bash
# The Debian package as a plant's IT gets it: `cmake --build BUILD --target package` (CPack DEB)
# gives one .deb whose control data names its library dependencies (dpkg-shlibdeps) and the
# profiles as conffiles; unpacked into a scratch root with dpkg -x it holds the binary, which
# runs from there (--version), the DDS profiles under /etc/sprayplan, every unit of
# deploy/systemd pointing at the installed binary, the man page made from --help, the bash
# completion and the docs; where Cyclone DDS was built (CYCLONE = 1) also the Cyclone job
# client, which runs from there too, with libddsc in Depends.
# Usage: package_test.sh BUILD_DIR SCRATCH_DIR VERSION [CYCLONE]
set -euo pipefail
build=$1 scratch=$2 version=$3 cyclone=${4:-0}
src=$(cd "$(dirname "$0")/.." && pwd)
rm -rf "$scratch" && mkdir -p "$scratch"
fail() { echo "package_test: $*" >&2; exit 1; }

rm -f "$build"/sprayplan_*.deb
cmake --build "$build" --target package >"$scratch/package.log" 2>&1 || { cat "$scratch/package.log"; fail "cpack failed"; }
debs=("$build"/sprayplan_"$version"_*.deb)
[[ ${#debs[@]} -eq 1 && -f ${debs[0]} ]] || fail "expected one sprayplan_${version}_*.deb in $build"
deb=${debs[0]}
echo "package_test: $(basename "$deb"), $(stat -c %s "$deb") bytes"

dpkg-deb --field "$deb" Depends >"$scratch/depends"
for lib in libfastrtps libembree3 libassimp libegl-mesa0 libgl1-mesa-dri fastdds-tools; do
  grep -q "$lib" "$scratch/depends" || fail "Depends lacks $lib: $(cat "$scratch/depends")"
done
# Listed into variables first: with pipefail, `grep -q` quitting early can SIGPIPE tar and fail
# the pipeline although the line was there (seen once in a full ctest run).
control=$(dpkg-deb --ctrl-tarfile "$deb" | tar -t)
grep -q '^./conffiles$' <<<"$control" || fail "no conffiles"
conffiles=$(dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles)
grep -qx /etc/sprayplan/lan.xml <<<"$conffiles" || fail "lan.xml is no conffile"
grep -q '^./postinst$' <<<"$control" || fail "no postinst"

root=$scratch/root
dpkg -x "$deb" "$root"
out=$("$root/usr/bin/sprayplan" --version) || fail "the unpacked binary does not run"
[[ $(head -1 <<<"$out") == "sprayplan $version" ]] || fail "--version says '$out'"

for p in "$src"/deploy/profiles/*.xml; do
  cmp -s "$p" "$root/etc/sprayplan/$(basename "$p")" || fail "profile $(basename "$p") missing or changed"
done
units=0
for u in "$src"/deploy/systemd/*.service; do
  f="$root/usr/lib/systemd/system/$(basename "$u")"
  [[ -f $f ]] || fail "unit $(basename "$u") missing"
  exe=$(sed -n 's/^ExecStart=\([^ ]*\).*/\1/p' "$f")
  [[ -x "$root$exe" ]] || fail "unit $(basename "$u") starts $exe, which the package does not hold"
  ! grep -q 'example.invalid' "$f" || fail "unit $(basename "$u") has a placeholder link"
  units=$((units + 1))
done
((units >= 1)) || fail "no units"

man=$root/usr/share/man/man1/sprayplan.1.gz
[[ -f $man ]] || fail "no man page"
text=$(zcat "$man")
for word in coordinator evaluate "EXIT STATUS" /etc/sprayplan/lan.xml --gun-spacing --log-level Müller; do
  grep -q -- "$word" <<<"$text" || fail "man page lacks '$word'"
done
comp=$root/usr/share/bash-completion/completions/sprayplan
bash -n "$comp" || fail "completion does not parse"
# The completion offers plan's options as the binary lists them.
words=$(bash -c "source '$comp'; COMP_WORDS=('$root/usr/bin/sprayplan' plan --gun); COMP_CWORD=2; _sprayplan; echo \"\${COMPREPLY[*]}\"")
[[ $words == *--gun-spacing* ]] || fail "completion of 'plan --gun' gave '$words'"
client=$root/usr/bin/sprayplan-cyclone-client
if [[ $cyclone == 1 ]]; then
  grep -q libddsc "$scratch/depends" || fail "Depends lacks libddsc (the Cyclone client): $(cat "$scratch/depends")"
  help=$("$client" --help) || fail "the unpacked Cyclone client does not run"
  for sub in submit jobs cancel; do
    grep -q "^  $sub" <<<"$help" || fail "the Cyclone client's --help lacks '$sub': $help"
  done
  [[ -f $root/etc/sprayplan/cyclone-localhost.xml ]] || fail "no cyclone-localhost.xml"
else
  [[ ! -e $client ]] || fail "a Cyclone client in a build without Cyclone"
fi
# The PKI script runs from the package and makes a cell's folders.
"$root/usr/bin/sprayplan-make-pki" "$scratch/pki" >/dev/null || fail "sprayplan-make-pki failed"
[[ -f $scratch/pki/worker-1/permissions.p7s ]] || fail "sprayplan-make-pki made no worker-1 folder"
grep -q 'openssl' "$scratch/depends" || fail "Depends lacks openssl (sprayplan-make-pki)"
for d in README.md deploy-README.md security.md copyright; do
  [[ -f $root/usr/share/doc/sprayplan/$d ]] || fail "doc $d missing"
done
echo "package_test: ok ($units units, $(find "$root" -type f | wc -l) files, Cyclone client: $cyclone)"
