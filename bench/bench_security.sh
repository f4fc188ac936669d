#!/usr/bin/env bash
# DDS-Security benchmark (issue 10): a secure B-pillar job against a plain one (2 worker
# processes of one thread, 2 patches; runs alternate plain/secure so load drifts hit both), and
# the discovery time of a coordinator and 2 or 8 workers with and without security (the PKI-DH
# handshakes and key exchanges; bench_dds_handshake). In a loopback-only network namespace when
# it can (tests/run_in_netns.sh).
#
#   bench/bench_security.sh [OUT_DIR] [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/build.sh >/dev/null
out=${1:-out/bench-security}
repeats=${2:-3}
mkdir -p "$out"
out=$(cd "$out" && pwd)
bin=$(pwd)/build/bin/sprayplan
if [[ -z "${SPRAYPLAN_IN_NETNS:-}" ]]; then
  exec env SPRAYPLAN_IN_NETNS=1 tests/run_in_netns.sh "$0" "$out" "$repeats"
fi
ids=""
for k in 3 4 5 6 7 8; do ids="$ids --identity worker-$k:worker"; done
# shellcheck disable=SC2086
deploy/security/make-pki.sh $ids "$out/pki" >/dev/null
"$bin" generate bpillar -o "$out/bpillar.ply" >/dev/null
timed() { local t0=$EPOCHREALTIME; "$@"; awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.3f\n", b - a }'; }

run() {  # $1 plain|secure, $2 workers, $3 domain, $4 mesh, $5 out, $6.. coordinator options
  local mode=$1 n=$2 domain=$3 mesh=$4 dir=$5 pids=() sec=()
  shift 5
  for ((k = 1; k <= n; ++k)); do
    [[ $mode == secure ]] && sec=(--security "$out/pki/worker-$k")
    "$bin" worker --domain "$domain" --id "w$k" --threads 1 --idle-exit 300 -q "${sec[@]}" & pids+=($!)
  done
  [[ $mode == secure ]] && sec=(--security "$out/pki/coordinator")
  sleep 1
  timed "$bin" coordinator "$mesh" -o "$dir" --domain "$domain" --min-workers "$n" -q "${sec[@]}" "$@" | tail -1
  kill "${pids[@]}" 2>/dev/null || true
  wait "${pids[@]}" 2>/dev/null || true
  fastdds shm clean >/dev/null 2>&1 || true
}

echo "bench_security: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), $repeats repeats"
domain=150
: >"$out/times.txt"
for ((r = 1; r <= repeats; ++r)); do
  for mode in plain secure; do
    t=$(run $mode 2 $((domain++)) "$out/bpillar.ply" "$out/bpillar-$mode-$r" --patches 2)
    echo "bpillar $mode $r $t" >>"$out/times.txt"
  done
done

/usr/bin/python3 - "$out" "$repeats" <<'PY'
import json, statistics, sys
out, repeats = sys.argv[1], int(sys.argv[2])
wall = {}
for line in open(f"{out}/times.txt"):
    job, mode, r, t = line.split()
    wall.setdefault((job, mode), []).append(float(t))
def dist(name):
    return json.load(open(f"{out}/{name}/report.json"))["distribution"]
med = statistics.median
print("| job (2 workers, 2 patches) | plain wall (s) | secure wall (s) | secure / plain | plain patches phase (s) | secure patches phase (s) |")
print("|---|---|---|---|---|---|")
pp = [dist(f"bpillar-plain-{r}")["timings_s"]["patches"] for r in range(1, repeats + 1)]
sp = [dist(f"bpillar-secure-{r}")["timings_s"]["patches"] for r in range(1, repeats + 1)]
p, s = med(wall[("bpillar", "plain")]), med(wall[("bpillar", "secure")])
print(f"| B-pillar, median of {repeats} | {p:.2f} | {s:.2f} | {s / p:.3f} | {med(pp):.2f} | {med(sp):.2f} |")
PY
echo
# The handshakes: a job's own waiting for workers hides them (the workers are up long before the
# coordinator's set-up ends), so they are timed from the participants' creation on, one
# measurement per process (bench_dds_handshake), domains 168-179.
hs=build/bench/bench_dds_handshake
echo "| workers | plain: all discovered (s) | secure (s) | secure − plain (s) |"
echo "|---|---|---|---|"
domain=168
for n in 2 8; do
  plain=() secure=()
  for ((r = 1; r <= repeats && r <= 3; ++r)); do
    plain+=("$("$hs" "$out/pki" "$n" plain $((domain++)) 2>/dev/null || echo nan)")
    secure+=("$("$hs" "$out/pki" "$n" secure $((domain++)) 2>/dev/null || echo nan)")
  done
  /usr/bin/python3 -c 'import statistics, sys
n, k = sys.argv[1], int(sys.argv[2])
p, s = [float(x) for x in sys.argv[3:3 + k]], [float(x) for x in sys.argv[3 + k:]]
mp, ms = statistics.median(p), statistics.median(s)
print(f"| {n} | {mp:.3f} | {ms:.3f} | {ms - mp:.3f} |")' "$n" "${#plain[@]}" "${plain[@]}" "${secure[@]}"
done
echo "(median of up to 3; the coordinator and each worker a participant of one process)"
