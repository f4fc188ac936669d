#!/usr/bin/env bash
# Distribution benchmark (issue 5): the B-pillar planned locally, in-process with 2 workers,
# and over Fast DDS with 1 and with 2 worker processes of one thread each, 2 patches. Prints
# wall times, phases, per-patch solve and transport figures, and the goals' ratios. Runs in a
# loopback-only network namespace when it can (tests/run_in_netns.sh).
#
#   bench/bench_distribution.sh [OUT_DIR] [PATCHES]
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/build.sh >/dev/null
out=${1:-out/bench-distribution}
patches=${2:-2}
mkdir -p "$out"
bin=$(pwd)/build/bin/sprayplan
"$bin" generate bpillar -o "$out/bpillar.ply" >/dev/null
if [[ -z "${SPRAYPLAN_IN_NETNS:-}" ]]; then
  exec env SPRAYPLAN_IN_NETNS=1 tests/run_in_netns.sh "$0" "$out" "$patches"
fi
timed() { local t0=$EPOCHREALTIME; "$@"; awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.3f\n", b - a }'; }

echo "bench_distribution: $(nproc) cores, patches $patches"
t_local=$(timed "$bin" plan "$out/bpillar.ply" -o "$out/local" -q 2>/dev/null | tail -1)
t_inproc=$(timed "$bin" plan "$out/bpillar.ply" -o "$out/in-process" --workers 2 --patches "$patches" -q | tail -1)
dds_run() {  # $1 workers, $2 domain, $3 out
  local pids=()
  for ((k = 0; k < $1; ++k)); do
    "$bin" worker --domain "$2" --id "w$k" --threads 1 --idle-exit 120 -q & pids+=($!)
  done
  timed "$bin" coordinator "$out/bpillar.ply" -o "$out/$3" --domain "$2" --patches "$patches" --min-workers "$1" -q | tail -1
  kill "${pids[@]}" 2>/dev/null || true
  wait "${pids[@]}" 2>/dev/null || true
}
t_dds1=$(dds_run 1 201 dds-1-worker)
t_dds2=$(dds_run 2 202 dds-2-workers)

/usr/bin/python3 - "$out" "$t_local" "$t_inproc" "$t_dds1" "$t_dds2" <<'PY'
import json, sys
out = sys.argv[1]
t = dict(zip(["local", "in-process", "dds-1-worker", "dds-2-workers"], map(float, sys.argv[2:6])))
print("| run | wall (s) | setup | decomposition + coarse level | patches | global descent | rest | waiting for workers |")
print("|---|---|---|---|---|---|---|---|")
for name in t:
    r = json.load(open(f"{out}/{name}/report.json"))
    d = r.get("distribution")
    if d is None:
        print(f"| {name} | {t[name]:.2f} | | | | | | |")
        continue
    ts = d["timings_s"]
    rest = t[name] - ts["setup"] - ts["decomposition"] - ts["patches"] - ts["global_descent"]
    print(f"| {name} | {t[name]:.2f} | {ts['setup']:.2f} | {ts['decomposition']:.2f} | {ts['patches']:.2f} | "
          f"{ts['global_descent']:.2f} ({100*ts['global_descent']/t[name]:.0f} %) | {rest:.2f} | {ts['waiting_for_workers']:.2f} |")
print()
print("| run | patch | worker | task MB | result MB | solve on worker (s) | round trip (s) | transport + wait (s) |")
print("|---|---|---|---|---|---|---|---|")
overhead = {}
for name in ["in-process", "dds-1-worker", "dds-2-workers"]:
    d = json.load(open(f"{out}/{name}/report.json"))["distribution"]
    o = 0
    for p in d["per_patch"]:
        extra = p["round_trip_s"] - p["solve_s"]
        o += extra
        print(f"| {name} | {p['patch']} | {p['worker']} | {p['task_bytes']/1e6:.1f} | {p['result_bytes']/1e6:.2f} | "
              f"{p['solve_s']:.2f} | {p['round_trip_s']:.2f} | {extra:.2f} |")
    overhead[name] = o
print()
d2 = json.load(open(f"{out}/dds-2-workers/report.json"))["distribution"]
print(f"- 2 worker processes against 1: {t['dds-1-worker']/t['dds-2-workers']:.2f}x faster (issue 5's goal >= 1.6)")
print(f"- DDS with 2 workers against in-process with 2 threads: {t['dds-2-workers']/t['in-process']:.2f}x the time (goal <= 1.3)")
# The DDS overhead: per patch, what the round trip adds to the worker's own time (the task
# fetch and the result's way back), plus the job's transfer, against the whole run; discovery
# (waiting for the workers) is listed apart.
dds_over = max(p["round_trip_s"] - p["solve_s"] for p in d2["per_patch"])
print(f"- DDS overhead in the 2-worker run: {dds_over:.2f} s of {t['dds-2-workers']:.2f} s = "
      f"{100*dds_over/t['dds-2-workers']:.1f} % (goal < 10 %); discovery and waiting for workers {d2['timings_s']['waiting_for_workers']:.2f} s")
print(f"- job message {d2['job_bytes']/1e6:.2f} MB")
# The coordinator's own work: everything of the 2-worker run but the patches' phase (set-up,
# decomposition and coarse level, global descent, final evaluation and outputs). Issue 11's goal
# is at most 10 %.
own = t["dds-2-workers"] - d2["timings_s"]["patches"]
print(f"- the coordinator's own work in the 2-worker run: {own:.2f} s of {t['dds-2-workers']:.2f} s = "
      f"{100*own/t['dds-2-workers']:.0f} % (goal <= 10 %); 2 worker processes against 1: "
      f"{t['dds-1-worker']/t['dds-2-workers']:.2f}x (goal >= 1.85)")
PY
