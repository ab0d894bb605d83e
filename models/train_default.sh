#!/usr/bin/env bash
# Regenerates models/default.mmodel.json: the training pairs from `medmesh synth` (phantoms and the
# real masks of models/README.md's "Training data", minus the structures models/splits.sh holds out
# for evaluation), then `medmesh train`. Same seeds, same data → same model (models/README.md).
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
echo "train_default: wrote $OUT (work dir $WORK)"
