#!/usr/bin/env bash
# Marching Cubes beside VTK's vtkDiscreteFlyingEdges3D (issue: MC at or under 1.0x VTK) on the same
# masks: a rippled ellipsoid on 512x512x128 (0.7 x 0.7 x 2.5 mm) and 512x512x400 (0.7 x 0.7 x 0.8 mm),
# written once as NIfTI. VTK runs in Python (Debian python3-vtk9, a bench-only dependency; its SMP
# backend is TBB, as ours), medmesh in bench/medmesh_bench; both all cores, medians of 3, on the
# voxel array already in memory (reading the file is not timed).
# Usage: bench/mc_vs_vtk.sh [WORKDIR]   (BENCH=path/to/medmesh_bench, PYTHON=/usr/bin/python3)
set -euo pipefail
BENCH=${BENCH:-$(dirname "$0")/../build/bench/medmesh_bench}
PYTHON=${PYTHON:-/usr/bin/python3}
WORK=${1:-$(mktemp -d)}
mkdir -p "$WORK"
"$PYTHON" -c 'import vtkmodules, numpy' 2>/dev/null || { echo "needs python3-vtk9 and python3-numpy (apt-get install python3-vtk9)"; exit 2; }
echo "| mask | faces medmesh | faces VTK | medmesh ms | VTK ms | ratio |"
echo "|---|---|---|---|---|---|"
for spec in 128:2.5 400:0.8; do
  nz=${spec%%:*} dz=${spec##*:}
  mask="$WORK/blob_512x512x$nz.nii"
  read -r vtk_ms vtk_faces < <("$PYTHON" - "$mask" "$nz" "$dz" "$(dirname "$0")" <<'PY'
import sys, time
sys.path.insert(0, sys.argv[4])
from rippled_ellipsoid import rippled_ellipsoid, write_nifti
from vtkmodules.vtkFiltersGeneral import vtkDiscreteFlyingEdges3D
path, nz, dz = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
image = rippled_ellipsoid(nz, dz)
write_nifti(image, path)
times, faces = [], 0
for _ in range(3):
    fe = vtkDiscreteFlyingEdges3D()
    fe.SetInputData(image)
    fe.SetValue(0, 1)
    fe.ComputeNormalsOff()
    fe.ComputeGradientsOff()
    fe.ComputeScalarsOff()
    t0 = time.perf_counter()
    fe.Update()
    times.append((time.perf_counter() - t0) * 1000)
    faces = fe.GetOutput().GetNumberOfCells()
print(f"{sorted(times)[1]:.1f} {faces}")
PY
)
  line=$(MEDMESH_BENCH_MASK="$mask" "$BENCH" --benchmark_filter='BM_MarchingCubesOfMaskFile' 2>/dev/null | grep '_median')
  ours_ms=$(awk '{print $2}' <<< "$line")
  ours_faces=$(grep -o 'faces=[0-9.]*[kM]*' <<< "$line" | cut -d= -f2)
  ratio=$(awk -v a="$ours_ms" -v b="$vtk_ms" 'BEGIN { printf "%.2f", a / b }')
  echo "| 512x512x$nz | $ours_faces | $vtk_faces | $ours_ms | $vtk_ms | $ratio |"
done
