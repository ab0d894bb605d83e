#pragma once
// Slice consistency that survives smoothing: every vertex is moved back into a box around the
// position it had before (the consistency box of docs/algorithms.md, "Slice-aware reconstruction"),
// half-extents along three orthonormal axes. Default use: in-plane half a pixel, along the slice
// axis half a fine-grid step, so no kept-slice pixel centre changes side.
#include <array>

#include "medmesh/mesh.hpp"

namespace medmesh::filters {

struct DisplacementBox {
  std::array<Vec3, 3> axes{Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};  // orthonormal, world
  Vec3 half_extent_mm = Vec3::Constant(0.5);
};

// Clamps each vertex's displacement from `before` (same vertex count) into the box; returns how
// many vertices moved.
std::size_t clamp_displacement(Mesh& mesh, const Positions& before, const DisplacementBox& box);

}  // namespace medmesh::filters
