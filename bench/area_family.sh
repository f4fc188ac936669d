#!/usr/bin/env bash
# Issue 11, item 4: does every phase grow linearly with the surface area? The project's B-pillar
# (deploy/demo.sh's workpiece) is planned at ×1, ×2, ×3 and ×5 its area (`--unit-scale √k`: the
# spacings, distances and footprint stay in mm, so samples and guns grow k-fold). For each phase
# of report.json it prints the seconds, the seconds per unit of area against ×1 (1.00: linear;
# above: it grows faster than the area), and the process's peak resident memory when the phase
# ended, and the same for the pair evaluations and the whole run.
#
#   bench/area_family.sh [OUT_DIR] [AREAS]      e.g. AREAS="1 2 3 5" (the default); PLAN_ARGS: more plan options
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/build.sh >/dev/null
out=${1:-out/bench-area}
areas=${2:-1 2 3 5}
mkdir -p "$out"
bin=$(pwd)/build/bin/sprayplan
"$bin" generate bpillar -o "$out/bpillar.ply" >/dev/null
echo "area family: $(nproc) cores; $(awk '{ printf "load %s %s %s", $1, $2, $3 }' /proc/loadavg); plan ${PLAN_ARGS:-(defaults)}"
reports=()
for k in $areas; do
  scale=$(awk -v k="$k" 'BEGIN { printf "%.9g", sqrt(k) }')
  t0=$EPOCHREALTIME
  # shellcheck disable=SC2086  # PLAN_ARGS: words for the command line
  "$bin" plan "$out/bpillar.ply" --unit-scale "$scale" -o "$out/x$k" -q ${PLAN_ARGS:-} >/dev/null
  awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.3f\n", b - a }' >"$out/x$k/wall_s"
  reports+=("$k=$out/x$k")
done
/usr/bin/python3 - "${reports[@]}" <<'PY'
import json, sys
runs = []
for arg in sys.argv[1:]:
    k, d = arg.split("=", 1)
    r = json.load(open(f"{d}/report.json"))
    r["wall_s"] = float(open(f"{d}/wall_s").read())
    runs.append((float(k), r))
k0, r0 = runs[0]
def area(r):
    return r["workpiece"]["area_mm2"]
head = " | ".join(f"×{k:g}: s / per area vs ×{k0:g} / peak MiB" for k, _ in runs)
print(f"\n| phase | {head} |")
print("|---|" + "---|" * len(runs))
def row(name, get, unit="s", peak=None):
    base = get(r0) / area(r0) if get(r0) else 0
    cells = []
    for k, r in runs:
        v = get(r)
        rel = (v / area(r)) / base if base else float("nan")
        p = peak(r) if peak else None
        cells.append(f"{v:.2f} / {rel:.2f}" + (f" / {p:.0f}" if p is not None else ""))
    print(f"| {name} | " + " | ".join(cells) + " |")
for name in r0["timings_s"]:
    if name == "total": continue
    row(name, lambda r, n=name: r["timings_s"].get(n, 0), peak=lambda r, n=name: r.get("peak_resident_mib", {}).get(n, float("nan")))
row("total (report)", lambda r: r["timings_s"]["total"], peak=lambda r: r["peak_resident_mib"]["process"])
row("wall, with the outputs", lambda r: r["wall_s"])
print("\n| run | area (mm²) | samples | finest guns | visible pairs | pair evaluations | per area vs ×1 | dense interior mean / max (%) |")
print("|---|---|---|---|---|---|---|---|")
e0 = r0["solver"]["pair_evaluations"] / area(r0)
for k, r in runs:
    s = r["solver"]
    d = r["stats"]["dense"]["interior"]
    pairs = r["counts"]["visible_pairs"]
    print(f"| ×{k:g} | {area(r):.0f} | {r['counts']['samples']} | {r['counts']['guns']} | {pairs} | "
          f"{s['pair_evaluations'] / 1e6:.1f} M | {s['pair_evaluations'] / area(r) / e0:.2f} | "
          f"{100 * d['mean_abs_rel_error']:.3f} / {100 * d['max_abs_rel_error']:.2f} |")
PY
