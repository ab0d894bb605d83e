#!/usr/bin/env bash
# A Marching Cubes mesh upload through medmesh's default path (grid recovered, slice-aware) beside
# VTK's vtkWindowedSincPolyDataFilter (20 iterations, pass band 0.1, normalised coordinates: 3D
# Slicer's smoothing) on the same mesh (slice-aware issue: at most 3.5x). The mesh is MC of the
# rippled ellipsoid of bench/mc_vs_vtk.sh at 512 x 512 x NZ, 0.7 x 0.7 x 2.5 mm (NZ = 128: ~1M faces).
# medmesh is timed end to end (`medmesh optimize IN.ply OUT.drc`: read, recover, reconstruct,
# encode); VTK only its filter, on the mesh already in memory. Medians of 3, all cores.
# Usage: bench/mesh_upload_vs_vtk.sh [WORKDIR]   (MEDMESH=path/to/medmesh, PYTHON=/usr/bin/python3, NZ)
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=${MEDMESH:-$HERE/../build/cli/medmesh}
PYTHON=${PYTHON:-/usr/bin/python3}
WORK=${1:-$(mktemp -d)}
NZ=${NZ:-128}
mkdir -p "$WORK"
"$PYTHON" -c 'import vtkmodules, numpy' 2>/dev/null || { echo "needs python3-vtk9 and python3-numpy (apt-get install python3-vtk9)"; exit 2; }
"$PYTHON" "$HERE/rippled_ellipsoid.py" "$WORK/mask.nii" "$NZ" 2.5
"$BIN" mc "$WORK/mask.nii" "$WORK/mc.ply" 2>/dev/null
read -r vtk_ms faces < <("$PYTHON" - "$WORK/mc.ply" <<'PY'
import sys, time
from vtkmodules.vtkFiltersCore import vtkWindowedSincPolyDataFilter
from vtkmodules.vtkIOPLY import vtkPLYReader
reader = vtkPLYReader()
reader.SetFileName(sys.argv[1])
reader.Update()
mesh = reader.GetOutput()
times = []
for _ in range(3):
    sinc = vtkWindowedSincPolyDataFilter()
    sinc.SetInputData(mesh)
    sinc.SetNumberOfIterations(20)
    sinc.SetPassBand(0.1)
    sinc.NormalizeCoordinatesOn()
    sinc.BoundarySmoothingOff()
    sinc.FeatureEdgeSmoothingOff()
    sinc.NonManifoldSmoothingOn()
    t0 = time.perf_counter()
    sinc.Update()
    times.append((time.perf_counter() - t0) * 1000)
print(f"{sorted(times)[1]:.1f} {mesh.GetNumberOfCells()}")
PY
)
times=()
for _ in 1 2 3; do
  t0=$(date +%s.%N)
  report=$("$BIN" optimize "$WORK/mc.ply" "$WORK/out.drc" 2>&1) || { echo "$report" >&2; exit 1; }
  t1=$(date +%s.%N)
  times+=("$(echo "($t1 - $t0) * 1000" | bc -l)")
done
ours_ms=$(printf '%s\n' "${times[@]}" | sort -g | sed -n 2p)
# The report without its progress fragments ("[stage] N%", carriage-return separated).
report=$(tr '\r' '\n' <<< "$report" | sed -E 's/\[[^]]*\] +[0-9]+% *//g' | grep .)
grep -q "grid recovered" <<< "$report" || echo "warning: the grid was not recovered: $report" >&2
echo "| input faces | medmesh optimize ms (end to end) | VTK windowed sinc ms (filter only) | ratio |"
echo "|---|---|---|---|"
awk -v f="$faces" -v a="$ours_ms" -v b="$vtk_ms" 'BEGIN { printf "| %d | %.0f | %.0f | %.2f |\n", f, a, b, a / b }'
echo "medmesh's report:"
echo "$report"
