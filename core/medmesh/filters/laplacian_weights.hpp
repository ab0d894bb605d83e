#pragma once
// Laplacian weights over the 1-ring: uniform (the paper's eq. 5), or cotangent ω_uv = cot α_uv + cot β_uv (eq. 6)
// with each cot clamped to [0, c_max] (c_max = 10) and a uniform fallback when Σω ≤ 1e-8, because MC meshes are full
// of obtuse angles and slivers (docs/algorithms.md, "Staircase-sensitive Laplacian").
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "medmesh/mesh.hpp"

namespace medmesh::filters {

enum class LaplacianWeighting { Uniform, Cotangent };

struct CotangentParams {
  // cot 10 ≈ a 5.7° angle: slivers of MC meshes cannot dominate a ring.
  double c_max = 10.0;
  // Rows whose clamped cotangents sum to at most this fall back to uniform weights.
  double min_weight_sum = 1e-8;
};

// Row-normalised weights w_uv (Σ_u w_uv = 1 for every vertex with neighbours), one per entry of
// topo.vertex_vertices.indices. Degenerate triangles (repeated or coincident corners) add nothing.
// Returns the number of vertices that fell back to uniform weights.
std::size_t laplacian_weights(const Positions& vertices, const Triangles& faces, const MeshTopology& topo,
                              LaplacianWeighting weighting, const CotangentParams& cot, std::vector<double>& weights);

// Σ_u w_uv x_u over the ring of vertex v (zero for a vertex without neighbours).
inline Vec3 weighted_ring_sum(const Positions& x, const MeshTopology& topo, std::span<const double> weights,
                              std::size_t v) {
  const Csr& vv = topo.vertex_vertices;
  Vec3 p = Vec3::Zero();
  for (auto e = static_cast<std::size_t>(vv.offsets[v]); e < static_cast<std::size_t>(vv.offsets[v + 1]); ++e)
    p += weights[e] * x.row(vv.indices[e]).transpose();
  return p;
}

// out_v = Σ_u w_uv x_u; a vertex without neighbours keeps x_v. `out` must not alias `x`.
void neighbour_average(const Positions& x, const MeshTopology& topo, std::span<const double> weights, Positions& out);

}  // namespace medmesh::filters
