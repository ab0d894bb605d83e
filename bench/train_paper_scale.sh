#!/usr/bin/env bash
# `medmesh train` at the paper's scale (its training set has about 2.2M facet pairs; performance
# issue: at most 10 minutes on 2 cores). Makes two draws of 40 rotated phantoms with `medmesh synth`
# (seeds 1000 and 3000, k = 2..6, contour noise 0.5 voxel; about 2.27M coarse facets in all), then
# times `medmesh train` on them with the shipped model's flags (models/splits.sh) and prints the
# wall time, the peak RSS and the facet count. The phantoms are kept in WORKDIR for a second run.
# Usage: bench/train_paper_scale.sh [WORKDIR]   (MEDMESH=path/to/medmesh; CORES=list for taskset)
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=${MEDMESH:-$HERE/../build/cli/medmesh}
WORK=${1:-$(mktemp -d)}
source "$HERE/../models/splits.sh"
pin=()
[[ -n ${CORES:-} ]] && pin=(taskset -c "$CORES")
mkdir -p "$WORK"
for seed in 1000 3000; do
  [[ -d $WORK/phantoms-$seed ]] ||
    "$BIN" synth "$WORK/phantoms-$seed" --count 40 --seed "$seed" --k 2..6 --noise 0.5 --rotate > /dev/null 2>&1
done
facets=0
for ply in "$WORK"/phantoms-*/*/coarse.ply; do
  facets=$((facets + $(head -c 512 "$ply" | grep -a '^element face' | awk '{print $3}')))
done
/usr/bin/time -f '%e %M' -o "$WORK/time.txt" "${pin[@]}" "$BIN" train --data "$WORK/phantoms-1000" \
  --data "$WORK/phantoms-3000" --out "$WORK/model.mmodel.json" --seed 1 "${TRAIN_FLAGS[@]}" --name paper-scale \
  > "$WORK/train.log" 2>&1
read -r seconds peak_kb < "$WORK/time.txt"
echo "train_paper_scale: $facets coarse facets in 80 pairs; medmesh train took ${seconds} s, peak RSS $((peak_kb / 1024)) MiB"
tr '\r' '\n' < "$WORK/train.log" | grep -v '^\[' | grep -v '^ *$' | tail -1
