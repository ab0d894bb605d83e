#pragma once
// Vertex update towards target face normals (the paper's eq. 14 = Sun et al. 2007), in its equivalent centroid form
// x_i ← x_i + 1/|F(i)| Σ_{k∈F(i)} n_k (n_k·(c_k − x_i)) (docs/paper-map.md); Jacobi, 10 its [paper], boundary fixed.
#include <cstddef>
#include <string_view>

#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::filters {

struct VertexUpdateParams {
  int iterations = 10;
  bool fix_boundary = true;
  // A face that the step would turn against its target normal has its vertices' steps halved up
  // to this many times, then those vertices keep their previous position for the iteration.
  int max_step_halvings = 3;
};

struct VertexUpdateReport {
  // Faces whose full step would have flipped them (n_f(new)·n_target < 0 where it was ≥ 0),
  // summed over iterations; every one of them was prevented.
  std::size_t flips_prevented = 0;
};

// target_normals: one unit row per face, consistently oriented with the mesh (they stay fixed;
// centroids are recomputed every iteration). Zero rows (no target) exert no pull.
// orientation_guard (optional, one unit row per face): steps that would turn a face against its
// guard normal are prevented the same way, e.g. the cascade's input normals across all its stages.
VertexUpdateReport vertex_update(Mesh& mesh, const MeshTopology& topo, const Positions& target_normals,
                                 const VertexUpdateParams& params, const Progress& progress = {},
                                 std::string_view stage = "vertex update",
                                 const Positions* orientation_guard = nullptr);

}  // namespace medmesh::filters
