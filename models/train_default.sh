#!/usr/bin/env bash
# Regenerates models/default.mmodel.json: the training pairs from `medmesh synth` (phantoms and the
# real masks of models/README.md's "Training data", minus the structures models/splits.sh holds out
# for evaluation), then `medmesh train` (the cascade) and `medmesh train --slice-prior` (the learned
# slice prior, in the same file). Same seeds, same data → same model (models/README.md).
# Usage: REAL=DIR models/train_default.sh [WORKDIR] [OUT]   (MEDMESH=path/to/medmesh; REAL: the folder
# of real masks, one subfolder per structure with hr_mask.nii.gz, as listed in models/README.md)
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=${MEDMESH:-$HERE/../build/cli/medmesh}
REAL=${REAL:-}
WORK=${1:-$(mktemp -d /tmp/medmesh-train-XXXX)}
OUT=${2:-$HERE/default.mmodel.json}
source "$HERE/splits.sh"
[[ -n $REAL && -d $REAL ]] || { echo "train_default: set REAL to the folder of real masks (models/README.md, \"Training data\")" >&2; exit 2; }
mkdir -p "$WORK"
rm -rf "$WORK/train-phantoms" "$WORK/train-real"
"$BIN" synth "$WORK/train-phantoms" --count 24 --seed 1000 --k 2..6 --noise 0.5 --rotate > /dev/null
masks=()
for c in "${TRAIN_REAL[@]}"; do masks+=(--from-mask "$REAL/$c/hr_mask.nii.gz"); done
"$BIN" synth "$WORK/train-real" "${masks[@]}" --k 2..5 --seed 1100 > /dev/null
"$BIN" train --data "$WORK/train-phantoms" --data "$WORK/train-real" --out "$OUT" --seed 1 \
  "${TRAIN_FLAGS[@]}" --name default \
  --description "medmesh default cascade: staircase MC meshes of segmentation masks with slices 1-7.5 mm apart"
# Second step: the learned slice prior of the slice-aware path, on the same pairs plus a second draw of
# the real structures at thicker slices (k = 3..6), added to the same file.
"$BIN" synth "$WORK/train-real-thick" "${masks[@]}" --k 3..6 --seed 1200 > /dev/null
"$BIN" train --slice-prior --base "$OUT" --data "$WORK/train-phantoms" --data "$WORK/train-real" \
  --data "$WORK/train-real-thick" --out "$OUT" --seed 1 \
  --description "medmesh default: slice-aware reconstruction with a learned slice prior for masks and MC meshes, the paper's cascade for other meshes (slices 1-7.5 mm apart)"
echo "train_default: wrote $OUT (work dir $WORK)"
