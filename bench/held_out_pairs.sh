#!/usr/bin/env bash
# Writes the held-out evaluation pairs of bench/quality_table.sh: 10 rotated phantoms (a seed never
# used in training) and the held-out real structures of models/splits.sh.
# Usage: bench/held_out_pairs.sh WORKDIR   (MEDMESH=path/to/medmesh, REAL=path/to/real masks,
# K=slice factors, default 3..6: slices 3-6x the in-plane spacing, where thick-slice masks hurt)
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=${MEDMESH:-$HERE/../build/cli/medmesh}
REAL=${REAL:-}  # the real masks of models/README.md, "Training data"; unset: phantoms only
WORK=$1
K=${K:-3..6}
source "$HERE/../models/splits.sh"
mkdir -p "$WORK"
rm -rf "$WORK/held-phantoms" "$WORK/held-real"
"$BIN" synth "$WORK/held-phantoms" --count 10 --seed 2026 --k "$K" --noise 0.5 --rotate > /dev/null
if [[ -n $REAL && -d $REAL ]]; then
  masks=()
  for c in "${HELD_OUT_REAL[@]}"; do masks+=(--from-mask "$REAL/$c/hr_mask.nii.gz"); done
  "$BIN" synth "$WORK/held-real" "${masks[@]}" --k "$K" --seed 2100 > /dev/null
else
  echo "held_out_pairs: REAL is not a folder of real masks; phantoms only" >&2
fi
ls -d "$WORK"/held-*
