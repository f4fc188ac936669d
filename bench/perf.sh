#!/usr/bin/env bash
# Speed figures of issue 11 in one table: the pair kernel in ns per pair for 1 and 2 threads,
# alone and beside a competing busy process (OpenMP's default waiting and OMP_WAIT_POLICY=passive),
# and the B-pillar's `plan` (the project's own, as deploy/demo.sh makes it): wall time, pair
# evaluations and the phases of report.json, on 1 and 2 threads, alone and beside the busy
# process; the area family (bench/area_family.sh: time and memory per phase against area); the
# hull (../shared/data/DTC-scaled.stl, when there) at HULL_SCALE its file size: time, memory, the
# far pairs; and the workers (bench/bench_distribution.sh: 2 DDS worker processes against 1, the
# coordinator's own share). The machine's load is printed with every figure: on a shared machine
# they move.
#
#   bench/perf.sh [OUT_DIR]        AREAS="1 2 3 5" (the default): the area family's areas; AREAS="": none
#                                  HULL_SCALE=150 (the default; the true size is 1000): ""  none
#                                  WORKERS=1 (the default): the workers' section; WORKERS="": none
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/build.sh >/dev/null
out=${1:-out/bench-perf}
mkdir -p "$out"
bin=$(pwd)/build/bin/sprayplan
kernel=$(pwd)/build/bench/bench_kernel
"$bin" generate bpillar -o "$out/bpillar.ply" >/dev/null

busy=""
busy_start() { (while :; do :; done) & busy=$!; }
busy_stop() {
  if [[ -n "$busy" ]]; then
    kill "$busy"
    wait "$busy" 2>/dev/null || true  # 143: it ended by our SIGTERM
  fi
  busy=""
}
trap busy_stop EXIT
load() { awk '{ printf "load %s %s %s", $1, $2, $3 }' /proc/loadavg; }
timed() { local t0=$EPOCHREALTIME; "$@" >/dev/null; awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.2f", b - a }'; }

echo "perf: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'); $(load)"
echo
echo "## Pair kernel (bench_kernel: the B-pillar's finest level, Z and gradient)"
echo
kernel_row() {  # $1 label, then the environment
  local label=$1
  shift
  env "$@" "$kernel" --threads 1,2 --seconds 1.5 |
    awk -F'|' -v l="$label" -v ld="$(load)" '/^\| [0-9]/ { ns[$2 + 0] = $3 + 0; cores[$2 + 0] = $6 + 0 }
      END { printf "| %s | %.2f | %.2f | %.2f× | %.2f / %.2f | %s |\n", l, ns[1], ns[2], ns[1] / ns[2], cores[1], cores[2], ld }'
}
echo "| run | 1 thread (ns/pair) | 2 threads (ns/pair) | speed-up | cores used (1 / 2 threads) | load |"
echo "|---|---|---|---|---|---|"
kernel_row "alone"
busy_start
kernel_row "beside a busy process, OpenMP's default waiting"
kernel_row "beside a busy process, OMP_WAIT_POLICY=passive" OMP_WAIT_POLICY=passive
busy_stop
kernel_row "alone, OMP_WAIT_POLICY=passive" OMP_WAIT_POLICY=passive
echo

echo "## B-pillar plan (sprayplan plan, defaults)"
echo
plan_row() {  # $1 label, $2 threads, $3 dir, then the environment
  local label=$1 threads=$2 dir=$3
  shift 3
  local wall
  # shellcheck disable=SC2086  # plan_extra: words for the command line
  wall=$(timed env "$@" "$bin" plan "$out/bpillar.ply" -o "$out/$dir" --threads "$threads" -q ${plan_extra:-})
  /usr/bin/python3 - "$out/$dir/report.json" "$label" "$threads" "$wall" "$(load)" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
t = r["timings_s"]
s = r["solver"]
levels = "+".join(f"{l['seconds']:.2f}" for l in s["levels"])
wls = "+".join(f"{w['solve']['seconds']:.2f}" for w in s["wls_rounds"] if w["round"] > 0) or "0"
opt = t.get("optimisation", 0)
evals = s["pair_evaluations"]
passes = s.get("jacobian_pair_passes", 0)
dense = r["stats"]["dense"]["interior"]
print(f"| {sys.argv[2]} | {sys.argv[3]} | {float(sys.argv[4]):.2f} | {evals / 1e6:.1f} M | {passes / 1e6:.0f} M | {opt:.2f} | {1e9 * opt / evals:.1f} | "
      f"{levels} | {wls} | {t.get('visibility', 0) + t.get('final visibility and simulation', 0):.2f} | "
      f"{t.get('dense evaluation', 0):.2f} | {100 * dense['mean_abs_rel_error']:.3f} / {100 * dense['max_abs_rel_error']:.2f} | {sys.argv[5]} |")
PY
}
echo "| run | threads | wall (s) | pair evaluations | Gauss–Newton product pair passes | optimisation (s) | ns per pair (optimisation / evaluations) | levels (s) | weighted rounds (s) | visibility (s) | dense evaluation (s) | dense interior mean / max (%) | load |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
plan_row "alone" 1 plan-1
plan_row "alone" 2 plan-2
plan_extra="--solver gauss-newton" plan_row "alone, --solver gauss-newton" 2 plan-2-gauss-newton
busy_start
plan_row "beside a busy process" 1 busy-1
plan_row "beside a busy process" 2 busy-2
plan_row "beside a busy process, OMP_WAIT_POLICY=passive" 1 busy-1-passive OMP_WAIT_POLICY=passive
plan_row "beside a busy process, OMP_WAIT_POLICY=passive" 2 busy-2-passive OMP_WAIT_POLICY=passive
busy_stop
echo
echo "Phases of the run alone on 2 threads (report.json timings_s):"
/usr/bin/python3 -c '
import json, sys
for k, v in json.load(open(sys.argv[1]))["timings_s"].items(): print(f"  {k:34s} {v:8.3f} s")' "$out/plan-2/report.json"
if [[ -n "${AREAS-1 2 3 5}" ]]; then
  echo
  echo "## Area family (bench/area_family.sh: every phase's seconds per area against ×1, and its memory)"
  bench/area_family.sh "$out/area" "${AREAS-1 2 3 5}" | tail -n +2
fi
hull=../shared/data/DTC-scaled.stl
if [[ -n "${HULL_SCALE-150}" && -f "$hull" ]]; then
  echo
  echo "## Hull (../shared/data/DTC-scaled.stl --unit-scale ${HULL_SCALE-150}; 1000 is its true size, 6.3 m)"
  echo
  wall=$(timed "$bin" plan "$hull" --unit-scale "${HULL_SCALE-150}" -o "$out/hull" -q)
  /usr/bin/python3 - "$out/hull/report.json" "$wall" "$(load)" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
c, t, far = r["counts"], r["timings_s"], r.get("far_pairs", {})
peak = r.get("peak_resident_mib", {})
dense = r["stats"]["dense"]["interior"] if "dense" in r["stats"] else None
print(f"- wall {float(sys.argv[2]):.1f} s, peak {peak.get('process', 0):.0f} MiB; {c['samples']} samples, {c['guns']} guns; {sys.argv[3]}")
print("- phases: " + ", ".join(f"{k} {v:.1f} s" for k, v in t.items() if v >= 0.5))
if far:
    fs = far["samples"]
    print(f"- far pairs at the samples (gun beyond {far['beyond_mm']:.0f} mm = 2 d_max): {100 * fs['share_of_pairs']:.1f} % "
          f"of the pairs, {100 * fs['share_of_deposit']:.3f} % of the deposit")
if dense:
    print(f"- dense interior mean / max: {100 * dense['mean_abs_rel_error']:.3f} / {100 * dense['max_abs_rel_error']:.2f} %")
PY
fi
if [[ -n "${WORKERS-1}" ]]; then
  echo
  echo "## Workers (bench/bench_distribution.sh: the B-pillar in 2 patches, worker processes of one thread)"
  echo
  bench/bench_distribution.sh "$out/workers"
fi
