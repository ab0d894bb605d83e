#!/bin/sh
# `medmesh train --slice-prior` on one phantom pair writes a model that the schema and the checksum
# rule accept (an implementation independent of the C++ writer) and that `medmesh optimize` runs.
# Usage: slice_prior_model_test.sh MEDMESH SOURCE_DIR
set -eu
bin=$1
src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" synth "$work/pairs" --count 1 --seed 5 --k 4 > /dev/null 2>&1
"$bin" train --slice-prior --base "$src/models/default.mmodel.json" --data "$work/pairs" \
  --out "$work/prior.mmodel.json" --prior-epochs 3 --json > "$work/train.json" 2> /dev/null
grep -q '"validation_rmse_slices"' "$work/train.json"
/usr/bin/python3 "$src/tests/check_model_schema.py" "$src/proto/cascade-model.schema.json" "$work/prior.mmodel.json"
pair=$(ls -d "$work"/pairs/*/ | head -n 1)
"$bin" optimize "$pair/coarse_mask.nii.gz" "$work/out.ply" --model "$work/prior.mmodel.json" 2> /dev/null
test -s "$work/out.ply"
