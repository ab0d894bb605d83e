#pragma once
// Staircase-sensitive Laplacian (the paper's eq. 4–7): v' = v + λ_v Σ ω_uv (u − v) / Σ ω_uv,
// cotangent ω (eq. 6), λ_v = 1 − d_v/d_max (eq. 7, kd-tree d_v), 5 iterations; not in the paper: ω in the
// voxel frame (slice axis squeezed), volume restored. Clamping, fallback and the local falloff:
// docs/algorithms.md, "Staircase-sensitive Laplacian".
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "medmesh/filters/laplacian_weights.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::staircase {

enum class StaircaseFalloff {
  Global,  // eq. 7: λ_v = 1 − d_v / d_max over the whole mesh [paper]
  Local    // Moench et al. 2010: λ_v = b + (1 − b) max(0, 1 − d_v / t) (docs/algorithms.md)
};

struct StaircaseLaplacianParams {
  int iterations = 5;                                                              // [paper]
  filters::LaplacianWeighting weighting = filters::LaplacianWeighting::Cotangent;  // eq. 6 [paper]
  filters::CotangentParams cot;  // clamped to [0, 10], uniform fallback for vanishing rows
  StaircaseFalloff falloff = StaircaseFalloff::Global;
  double local_radius_mm = 3.0;  // t of the local falloff (InVesalius t_max = 3)
  double local_floor = 0.0;      // b of the local falloff: 0 leaves vertices beyond t untouched
  bool fix_boundary = true;      // open-mesh boundary vertices never move
  // A step that turns a face normal against its pre-step direction is undone at that face's corners.
  bool guard_flips = true;
  // Not in the paper: afterwards, offset every vertex by δ·λ_v along its normal, δ chosen so that a
  // closed mesh encloses its input volume again (undoes the Laplacian's shrinkage where it acted).
  // On by default: eq. 7 alone loses 2-3 % of an organ phantom's volume at 1 mm / 4 mm slices
  // (tests/staircase_laplacian_test.cpp), outside the [0.98, 1.02] target; normals are unaffected.
  bool restore_volume = true;
  // Not in the paper: the cotangents of eq. 6 are taken with the mesh squeezed along the slice axis by
  // h/s (in-plane over slice spacing), the frame where an MC voxel is a cube. In world space a wall
  // between slices s = 6 mm apart is made of 1 × 6 mm slivers whose cotangents weight a vertex's
  // in-plane neighbours some 60 times above those across the step, so the step hardly moves (real
  // 1 × 1 × 6 mm masks kept 0.71× of their normal error). 0: h/s from the input's MC lattice
  // (estimate_slice_stretch; 1 where it shows none); 1: world frame, as in the paper; else the factor.
  double slice_stretch = 0.0;
  // The axis for slice_stretch; else Mesh::slice_direction; with neither the world frame is used.
  std::optional<Vec3> slice_direction;
};

struct StaircaseLaplacianReport {
  std::size_t staircase_vertices = 0;
  double d_max = 0.0;                     // mm, largest distance to a staircase vertex
  std::size_t uniform_fallback_rows = 0;  // summed over iterations
  std::size_t reverted_vertices = 0;      // by the flip guard, summed over iterations
  double volume_offset_mm = 0.0;          // δ of restore_volume (0 when off or the mesh is open)
  double slice_stretch = 1.0;             // the factor the cotangents were taken with
};

// h/s of an MC mesh of a mask with in-plane spacing h and slice spacing s along the unit `direction`:
// MC puts every vertex on a slice plane or half-way between two, so the vertices' levels along the
// axis form a lattice of step s/2, and edges within a level are h/√2 or h long (h is taken as their
// median). Returns 1 when the levels form no such lattice (a smoothed or non-MC mesh) or h/s ≥ 0.9.
double estimate_slice_stretch(const Mesh& mesh, const MeshTopology& topo, const Vec3& direction);

// λ_v per vertex (1 at staircase vertices); all zeros when there is no staircase vertex.
std::vector<double> staircase_step_weights(const Positions& vertices, std::span<const std::uint8_t> staircase,
                                           const StaircaseLaplacianParams& params, double* d_max = nullptr);

// Jacobi iterations of eq. 4 with the weights recomputed from the current positions; λ_v from the
// input positions; then the volume restore. A mesh without staircase vertices is left as it is.
StaircaseLaplacianReport staircase_laplacian(Mesh& mesh, const MeshTopology& topo,
                                             const StaircaseLaplacianParams& params,
                                             const std::vector<std::uint8_t>& staircase_vertices,
                                             const Progress& progress = {});

}  // namespace medmesh::staircase
