#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang, ASan + UBSan) into ${FUZZ_BUILD_DIR:-build-fuzz}
# and runs each from a seed corpus made of the project's own files:
# the test suite's malformed-mesh corpus, the bundled example's mask and mesh in every format, a
# hand-written NRRD, a DICOM SEG when pydicom is there, the shipped model, requests over them.
# By default each target runs a fixed number of inputs from a fixed seed (about 60 s each on a 2-core
# machine; CI), so a run is reproducible: the same build finds the same things. FUZZ_SECONDS=N runs
# each for N seconds instead (offline campaigns). A crash, leak, timeout or out-of-memory report fails
# the run; its input is kept in ${FUZZ_BUILD_DIR}/findings. Needs a built medmesh CLI for the seeds
# (MEDMESH, default build/cli/medmesh).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${FUZZ_BUILD_DIR:-build-fuzz}
SECONDS_EACH=${FUZZ_SECONDS:-}
BIN=${MEDMESH:-build/cli/medmesh}
TARGETS=(read_mesh_fuzzer read_volume_fuzzer model_file_fuzzer optimize_request_fuzzer)

# -O1 -g1 as the sanitizer build of .ci/run; only the fuzzers and the libraries they link.
CC=clang CXX=clang++ cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMEDMESH_BUILD_FUZZERS=ON \
  -DMEDMESH_BUILD_TESTS=OFF -DMEDMESH_BUILD_BENCH=OFF -DMEDMESH_SANITIZE=address,undefined \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1" > /dev/null
cmake --build "$BUILD" -j "${JOBS:-$(nproc)}" --target "${TARGETS[@]}"

seeds=$BUILD/seeds
rm -rf "$seeds"
mkdir -p "$seeds"/{mesh,volume,model,request} "$BUILD/findings"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The fuzzers read a selector byte first (read_mesh_fuzzer: 5 = sniff; read_volume_fuzzer: 4 = sniff).
with_selector() { { printf "$1"; cat "$2"; } > "$3"; }
# Requests: Content-Type line, query line, file name line, body.
request() { { printf '%s\n%s\n%s\n' "$1" "$2" "$3"; cat "$4"; } > "$5"; }

if [[ -x build/tests/io_malformed_test ]]; then
  MEDMESH_DUMP_MALFORMED="$work/malformed" build/tests/io_malformed_test --gtest_filter='*DumpCorpus*' > /dev/null
  for f in "$work"/malformed/*; do with_selector '\005' "$f" "$seeds/mesh/malformed_$(basename "$f")"; done
fi
# A 4x3x2 uint8 NIfTI-1 (0.5 x 0.5 x 2 mm, sform), single file and gzip; small seeds keep the
# decoders' executions fast.
python3 - "$work/mask.nii" <<'PY'
import struct, sys
header = bytearray(348)
struct.pack_into("<i", header, 0, 348)
struct.pack_into("<8h", header, 40, 3, 4, 3, 2, 1, 1, 1, 1)  # dim
struct.pack_into("<hh", header, 70, 2, 8)  # datatype uint8, bitpix
struct.pack_into("<8f", header, 76, 1, 0.5, 0.5, 2, 1, 1, 1, 1)  # pixdim
struct.pack_into("<f", header, 108, 352.0)  # vox_offset
struct.pack_into("<hh", header, 252, 0, 1)  # qform_code, sform_code
struct.pack_into("<12f", header, 280, 0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 2, 0)  # srow_x, y, z
header[344:348] = b"n+1\0"
voxels = bytes([0, 1, 1, 0, 0, 1, 1, 0, 0, 0, 0, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 0, 0, 0])
open(sys.argv[1], "wb").write(bytes(header) + bytes(4) + voxels)
PY
gzip -c "$work/mask.nii" > "$work/mask.nii.gz"
# A 4x3x2 uint8 NRRD, raw and gzip, LPS directions.
nrrd_header() {
  printf 'NRRD0004\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\nsizes: 4 3 2\n'
  printf 'space directions: (0.5,0,0) (0,0.5,0) (0,0,2)\nspace origin: (0,0,0)\nkinds: domain domain domain\n'
  printf 'encoding: %s\n\n' "$1"
}
nrrd_voxels() { printf '\0\1\1\0\0\1\1\0\0\0\0\0\0\1\1\0\0\1\1\0\0\0\0\0'; }
{ nrrd_header raw; nrrd_voxels; } > "$work/mask.nrrd"
{ nrrd_header gzip; nrrd_voxels | gzip -c; } > "$work/mask_gz.nrrd"
volumes=("$work/mask.nii.gz" "$work/mask.nii" "$work/mask.nrrd" "$work/mask_gz.nrrd")
if python3 -c 'import pydicom' 2> /dev/null; then
  python3 tests/pacs/make_seg_fixture.py "$work/seg.dcm" > /dev/null && volumes+=("$work/seg.dcm")
fi
for f in "${volumes[@]}"; do with_selector '\004' "$f" "$seeds/volume/$(basename "$f")"; done
meshes=(examples/blob_reference.drc)
if [[ -x $BIN ]]; then
  "$BIN" mc "$work/mask.nii" "$work/blob.ply" 2> /dev/null
  "$BIN" smooth "$work/blob.ply" "$work/small.ply" --method taubin 2> /dev/null || cp "$work/blob.ply" "$work/small.ply"
  for ext in obj stl off; do "$BIN" convert "$work/small.ply" "$work/small.$ext" 2> /dev/null || true; done
  meshes+=("$work"/small.*)
fi
for f in "${meshes[@]}"; do with_selector '\005' "$f" "$seeds/mesh/$(basename "$f")"; done
cp models/default.mmodel.json "$seeds/model/"
request "application/x-nifti" "labels=all&format=ply" "" "$work/mask.nii" "$seeds/request/nifti"
request "" "pipeline=cascade&stages=1&quantization=12" "upload.nii.gz" "$work/mask.nii.gz" "$seeds/request/multipart_gz"
request "application/x-nrrd" "label=1&slice_direction=0,0,1&frame=ras" "" "$work/mask.nrrd" "$seeds/request/nrrd"
request "application/x-draco" "decimate=0.5&decimate_error=0.2" "" examples/blob_reference.drc "$seeds/request/draco"

declare -A dict=([read_mesh_fuzzer]=mesh [read_volume_fuzzer]=volume [model_file_fuzzer]=model [optimize_request_fuzzer]=request)
# Inputs per target in the fixed-count mode: about 60 s each here (two at a time, ASan + UBSan).
declare -A runs=([read_mesh_fuzzer]=350000 [read_volume_fuzzer]=60000 [model_file_fuzzer]=50000 [optimize_request_fuzzer]=1000000)
run_target() {
  local t=$1 kind=${dict[$1]}
  mkdir -p "$BUILD/corpus/$kind"
  # -rss_limit_mb: 2 GiB of memory actually used catches any bomb that gets past the header-first
  # limits. -malloc_limit_mb: a single allocation may be as large as the decode sandbox's address
  # space (InputLimits::max_decode_memory_bytes, 8 GiB): DCMTK reserves an element's declared length
  # before reading it. Element lengths past the end of the file are refused before DCMTK sees them
  # (core/medmesh/volume/dicom_element_lengths.hpp), but a deflated data set is not walked, and there
  # such a reservation costs address space in the sandboxed child, not memory. -timeout: one input
  # may take at most 10 s.
  # -seed: a fixed mutation sequence (FUZZ_SEED, default 1), so a CI failure reproduces; 0 draws one.
  local budget=(-runs="${runs[$t]}")
  [[ -n $SECONDS_EACH ]] && budget=(-max_total_time="$SECONDS_EACH")
  ASAN_OPTIONS=detect_leaks=1 LSAN_OPTIONS="suppressions=$PWD/tests/fuzz/lsan.supp" "$BUILD/tests/fuzz/$t" \
    -seed="${FUZZ_SEED:-1}" "${budget[@]}" -rss_limit_mb=2048 -malloc_limit_mb=8192 \
    -timeout=10 -max_len=65536 -dict="tests/fuzz/$kind.dict" -artifact_prefix="$BUILD/findings/$t-" \
    -print_final_stats=1 "$BUILD/corpus/$kind" "$seeds/$kind" > "$BUILD/$t.log" 2>&1
}
# As many targets at once as there are cores (each fuzzer is one process on one core).
declare -A pids
for t in "${TARGETS[@]}"; do
  while (($(jobs -rp | wc -l) >= ${JOBS:-$(nproc)})); do wait -n || true; done
  run_target "$t" &
  pids[$t]=$!
done
status=0
for t in "${TARGETS[@]}"; do
  if ! wait "${pids[$t]}"; then
    echo "fuzz: $t found a problem; see $BUILD/$t.log and $BUILD/findings/" >&2
    grep -E -A30 '^==[0-9]+==|^SUMMARY' "$BUILD/$t.log" | head -60 >&2
    status=1
  fi
  echo "fuzz: $t: $(awk '/^stat::number_of_executed_units/ {print $2}' "$BUILD/$t.log") executions"
done
exit $status
