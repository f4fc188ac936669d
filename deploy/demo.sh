#!/usr/bin/env bash
# The main job on a workpiece the project makes itself: installs what is missing, builds,
# generates the B-pillar and plans its gun configuration cover.
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
./deploy/build.sh
mkdir -p out/demo
build/bin/sprayplan generate bpillar -o out/demo/bpillar.ply
build/bin/sprayplan plan out/demo/bpillar.ply -o out/demo
echo "demo: outputs in $(pwd)/out/demo: report.html (open it in a browser), guns.csv, samples.csv, dense.csv, report.json, coating.ply"
