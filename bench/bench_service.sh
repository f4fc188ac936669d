#!/usr/bin/env bash
# Service overhead benchmark (issue 9): the same job through `sprayplan coordinator` and through
# `sprayplan serve` + `sprayplan submit --wait`, with the same two worker processes of one thread
# each, alternately ROUNDS times. Prints each run's wall time (client side, process start to
# outputs written) and the median overhead of the service. Runs in a loopback-only network
# namespace when it can (tests/run_in_netns.sh). Domains 220-221.
#
#   bench/bench_service.sh [OUT_DIR] [ROUNDS] [SHAPE]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/bench-service}
rounds=${2:-3}
shape=${3:-bpillar}
mkdir -p "$out"
bin=$(pwd)/build/bin/sprayplan
if [[ -z "${SPRAYPLAN_IN_NETNS:-}" ]]; then
  "$bin" generate "$shape" -o "$out/part.ply" >/dev/null
  exec env SPRAYPLAN_IN_NETNS=1 tests/run_in_netns.sh "$0" "$out" "$rounds" "$shape"
fi
timed() { local t0=$EPOCHREALTIME; "$@" >/dev/null; awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.3f\n", b - a }'; }
opts=(--patches 2)
pids=()
for d in 220 221; do
  for k in 0 1; do "$bin" worker --domain "$d" --id "w$d-$k" --threads 1 --idle-exit 600 -q & pids+=($!); done
done
rm -rf "$out/state"
"$bin" serve --domain 221 --state-dir "$out/state" --min-workers 2 2>"$out/serve.log" & pids+=($!)
trap 'kill "${pids[@]}" 2>/dev/null || true; wait 2>/dev/null || true' EXIT
sleep 2
echo "bench_service: $(nproc) cores, $shape, ${opts[*]}, 2 workers of 1 thread"
echo "| round | coordinator (s) | serve + submit (s) | overhead |"
echo "|---|---|---|---|"
for ((r = 1; r <= rounds; ++r)); do
  tc=$(timed "$bin" coordinator "$out/part.ply" -o "$out/coordinator-$r" --domain 220 --min-workers 2 -q "${opts[@]}")
  ts=$(timed "$bin" submit "$out/part.ply" -o "$out/submit-$r" --domain 221 --job-id "bench-$r" --wait -q "${opts[@]}")
  cmp -s "$out/coordinator-$r/guns.csv" "$out/submit-$r/guns.csv" && same=same || same=DIFFERENT
  awk -v r="$r" -v c="$tc" -v s="$ts" -v same="$same" 'BEGIN { printf "| %d | %.2f | %.2f | %+.1f %% (guns %s) |\n", r, c, s, 100 * (s - c) / c, same }'
done
echo "the service's own time per job (journal writes, result message), from its log:"
grep "the service's own" "$out/serve.log" || true
