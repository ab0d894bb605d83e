#!/usr/bin/env bash
# The main job on the bundled example without the service: installs the Debian packages, builds,
# then coarse mask -> the default learned cascade -> metrics against the reference, beside the raw
# Marching Cubes surface.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build} bash scripts/build.sh
BIN=${BUILD_DIR:-build}/cli/medmesh
OUT=${OUT:-out}
mkdir -p "$OUT"
"$BIN" mc examples/blob_coarse_mask.nii.gz "$OUT/blob_mc.ply"
"$BIN" optimize examples/blob_coarse_mask.nii.gz "$OUT/blob_optimized.ply"
# PLY keeps the face order, so eval can count flipped faces against the input; Draco reorders.
"$BIN" convert "$OUT/blob_optimized.ply" "$OUT/blob_optimized.drc"
echo "== raw Marching Cubes vs reference =="
"$BIN" eval "$OUT/blob_mc.ply" examples/blob_reference.drc --no-self-intersections
echo "== medmesh optimize (default model) vs reference =="
"$BIN" eval "$OUT/blob_optimized.ply" examples/blob_reference.drc --input "$OUT/blob_mc.ply"
echo "result: $OUT/blob_optimized.drc"
