#!/usr/bin/env bash
# The slice-aware fine step along the slice axis, swept: for every pair folder (written by
# `medmesh synth`) and step factor F (in-plane pixels), `medmesh mc --interpolate slice-aware
# --interp-spacing F*pixel`, then `medmesh eval` against the pair's reference; prints per factor the
# mean distance (mm), mean normal error (deg) and pair count. Chose SliceAwareParams::axial_step_pixels.
# Usage: bench/axial_step_sweep.sh WORKDIR PAIRS_DIR... [-- FACTORS, default 1 1.25 1.5 2]
set -euo pipefail
BIN=${MEDMESH:-$(dirname "$0")/../build/cli/medmesh}
WORK=$1
shift
ROOTS=()
while (($#)) && [[ $1 != -- ]]; do ROOTS+=("$1"); shift; done
[[ ${1:-} == -- ]] && shift
read -r -a FACTORS <<< "${*:-1 1.25 1.5 2}"
mkdir -p "$WORK"
: > "$WORK/results.txt"
for root in "${ROOTS[@]}"; do
  for d in "$root"/*/; do
    c=$(basename "$d")
    pixel=$(jq '[.coarse_spacing[0], .coarse_spacing[1]] | min' "$d/meta.json")
    for f in "${FACTORS[@]}"; do
      "$BIN" mc "$d/coarse_mask.nii.gz" "$WORK/$c-$f.ply" --interpolate slice-aware --interp-spacing "$(echo "$pixel * $f" | bc -l)" 2>/dev/null
      "$BIN" eval "$WORK/$c-$f.ply" "$d/reference.ply" --json --no-self-intersections --samples 30000 2>/dev/null |
        jq -r --arg c "$c" --arg f "$f" '"\($c) \($f) \(.distance.mean) \(.normals.mean_deg)"' >> "$WORK/results.txt"
    done
  done
done
echo "factor mean_dist_mm normal_err_deg pairs"
awk '{m[$2]+=$3; n[$2]+=$4; c[$2]++} END {for (k in m) printf "%s %.4f %.2f %d\n", k, m[k]/c[k], n[k]/c[k], c[k]}' "$WORK/results.txt" | sort -n
