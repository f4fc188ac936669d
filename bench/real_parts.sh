#!/usr/bin/env bash
# Plans every real part in ../shared/data and the generated hat, rib-lip and bpillar with the
# default options, checks each run with recompute_check, and prints one table.
#
#   bench/real_parts.sh [OUT]      (default out/real_parts; BIN=folder of sprayplan and
#                                   recompute_check, default build/bin; POINTS=20000;
#                                   PLAN_ARGS=more plan options, e.g. "--solver gauss-newton")
#
# Scales (../shared/data/README.md): anchor_dense ×200, fandisk ×300, ALSTOM_TEST4 as is (mm);
# DTC-scaled.stl is a 6.3 m hull in metres: run at ×100 (a 0.63 m model), not ×1000, which would
# take millions of samples. Missing data files are skipped.
set -uo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/real_parts}
bin=${BIN:-build/bin}
points=${POINTS:-20000}
data=../shared/data
mkdir -p "$out"
for tool in sprayplan recompute_check; do
  [[ -x $bin/$tool ]] || { echo "real_parts: no $bin/$tool (build first, or set BIN)" >&2; exit 2; }
done

# name  mesh  unit-scale
parts=(
  "anchor_dense $data/anchor_dense.off 200"
  "fandisk $data/fandisk.off 300"
  "ALSTOM_TEST4 $data/ALSTOM_TEST4.off 1"
  "DTC-scaled(x100) $data/DTC-scaled.stl 100"
  "hat $out/hat.ply 1"
  "rib-lip $out/rib-lip.ply 1"
  "bpillar $out/bpillar.ply 1"
)
for shape in hat rib-lip bpillar; do
  "$bin/sprayplan" generate "$shape" -o "$out/$shape.ply" >/dev/null || exit 1
done

: >"$out/runs.txt"
for entry in "${parts[@]}"; do
  read -r name mesh scale <<<"$entry"
  dir=$out/${name%%(*}
  if [[ ! -r $mesh ]]; then
    echo "real_parts: $name: $mesh missing, skipped" >&2
    continue
  fi
  echo "real_parts: $name ..." >&2
  start=$(date +%s%N)
  # shellcheck disable=SC2086  # PLAN_ARGS: words for every plan's command line
  if ! "$bin/sprayplan" plan "$mesh" -o "$dir" --unit-scale "$scale" --quiet ${PLAN_ARGS:-} >"$dir.log" 2>&1; then
    echo "real_parts: $name: sprayplan plan failed: $(tail -1 "$dir.log")" >&2
    echo "$name $mesh $dir - failed" >>"$out/runs.txt"
    continue
  fi
  seconds=$(( ($(date +%s%N) - start) / 1000000 ))e-3
  "$bin/recompute_check" "$mesh" "$dir" --points "$points" --json >"$dir/recompute.json" 2>"$dir/recompute.err" ||
    echo "real_parts: $name: recompute_check failed: $(tail -1 "$dir/recompute.err")" >&2
  echo "$name $mesh $dir $seconds ok" >>"$out/runs.txt"
done

python3 - "$out/runs.txt" <<'PY' | tee "$out/table.md"
import json, sys

def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None

def pct(x):
    return "-" if x is None else f"{100 * x:.2f}"

def pick(section, *keys):
    """The first of keys that section holds (the reachable figures where the run reports them)."""
    for k in keys:
        if isinstance(section, dict) and k in section:
            return section[k], k
    return None, None

def mean_max(stat):
    if not isinstance(stat, dict):
        return "-", "-"
    return pct(stat.get("mean_abs_rel_error")), pct(stat.get("max_abs_rel_error"))

def dropped(rep):
    """Guns the run dropped (inadmissible): admissibility.finest_dropped, else any count named
    *drop* under counts, guns or admissibility."""
    adm = rep.get("admissibility", {})
    if isinstance(adm, dict) and isinstance(adm.get("finest_dropped"), (int, float)):
        return [("admissibility/finest_dropped", adm["finest_dropped"])]
    found = []
    def walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, path + [k])
        elif isinstance(node, (int, float)) and not isinstance(node, bool) and any("drop" in p for p in path):
            found.append(("/".join(path), node))
    walk(rep.get("counts", {}), ["counts"])
    walk(rep.get("guns", {}), ["guns"])
    walk(adm, ["admissibility"])
    return found

def guns_check(g):
    def show(v):
        return "-" if v is None else str(v)
    return f"{show(g.get('crossing_part'))} / {show(g.get('within_clearance'))}"

head = ["part", "triangles", "samples", "guns", "samples mean/max %", "dense mean/max %",
        "recomputed dense mean/max %", "unreachable % (report / recomputed)", "dropped guns", "recompute agreement",
        "guns crossing / within clearance", "seconds"]
rows, notes = [], set()
for line in open(sys.argv[1]):
    name, mesh, d, seconds, status = line.split()
    if status != "ok":
        rows.append([name] + ["-"] * (len(head) - 2) + ["failed"])
        continue
    rep = load(f"{d}/report.json") or {}
    chk = load(f"{d}/recompute.json") or {}
    stats = rep.get("stats", {})
    s_stat, s_key = pick(stats, "reachable", "interior_reachable", "all")
    dense_sec = stats.get("dense", rep.get("dense", {}))
    d_stat, d_key = pick(dense_sec, "reachable", "interior_reachable", "all")
    notes.add(f"report.json figures: stats.{s_key}, dense: {d_key}")
    sm, sx = mean_max(s_stat)
    dm, dx = mean_max(d_stat)
    cd = chk.get("dense", {})
    rm, rx = mean_max(cd.get("reachable"))
    reach = rep.get("reachability", {})
    rep_unreach = (reach.get("dense") or reach.get("samples") or {}).get("unreachable_area_share")
    drops = dropped(rep)
    drop = "-" if not drops else ", ".join(f"{int(v)}" for _, v in drops)
    if drops:
        notes.add("dropped guns from " + ", ".join(p for p, _ in drops))
    cs = chk.get("samples", {})
    agree = "-" if not cs else f"{cs['max_abs_diff_over_target']:.1e} ({cs['differ_1e-6']} > 1e-6)"
    counts = rep.get("counts", {})
    rows.append([name, str(counts.get("triangles", "-")), str(counts.get("samples", "-")), str(counts.get("guns", "-")),
                 f"{sm} / {sx}", f"{dm} / {dx}", f"{rm} / {rx}", f"{pct(rep_unreach)} / {pct(cd.get('unreachable_share'))}", drop, agree,
                 guns_check(chk.get("guns_check", {})), f"{float(seconds):.1f}"])

print("| " + " | ".join(head) + " |")
print("|" + "---|" * len(head))
for r in rows:
    print("| " + " | ".join(r) + " |")
print()
for n in sorted(notes):
    print(f"- {n}")
print("- guns crossing: the segment base -> gun crosses the part; within clearance: nearer the mesh than "
      "parameters.clearance_mm ('-' where the run has none)")
print("- recomputed: recompute_check's own naive model at random area-weighted points, reachable ones; "
      "agreement: max |program - recomputed| / target at samples.csv")
PY
