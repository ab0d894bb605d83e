#!/usr/bin/env bash
# Quick start, command 1: installs the Debian packages, builds medmesh, then runs the main job on
# the bundled example: coarse mask -> Marching Cubes -> smoothing -> metrics against the reference.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build} bash scripts/build.sh
BIN=${BUILD_DIR:-build}/cli/medmesh
OUT=${OUT:-out}
mkdir -p "$OUT"
"$BIN" mc examples/blob_coarse_mask.nii.gz "$OUT/blob_mc.ply"
"$BIN" smooth "$OUT/blob_mc.ply" "$OUT/blob_smoothed.ply" --method windowed-sinc
# PLY keeps the face order, so eval can count flipped faces against the input; Draco reorders.
"$BIN" convert "$OUT/blob_smoothed.ply" "$OUT/blob_smoothed.drc"
echo "== raw Marching Cubes vs reference =="
"$BIN" eval "$OUT/blob_mc.ply" examples/blob_reference.drc --no-self-intersections
echo "== windowed-sinc smoothed vs reference =="
"$BIN" eval "$OUT/blob_smoothed.ply" examples/blob_reference.drc --input "$OUT/blob_mc.ply"
echo "result: $OUT/blob_smoothed.drc"
