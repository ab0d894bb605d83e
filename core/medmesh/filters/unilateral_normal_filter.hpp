#pragma once
// Sun, Rosin, Martin, Langbein 2007 (the paper's eq. 9–10): n_i ← normalize(Σ_{j∈N_V(i)∪{i}} w_ij n_j),
// w_ij = (n_i·n_j − T)² where n_i·n_j > T; defaults T = 0.5, 20 normal its, 50 vertex its (Sun).
#include <span>
#include <string_view>
#include <vector>

#include "medmesh/filters/vertex_update.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::filters {

struct UnilateralNormalParams {
  double threshold = 0.5;  // T; the paper's staircase detection uses 0.6 with 6 iterations
  int iterations = 20;
};

// Jacobi iterations over N_V(f) including f itself (its weight (1 − T)² keeps the sum nonzero);
// every iteration renormalises. A face whose sum vanishes (a zero input normal) keeps its row.
Positions unilateral_normal_filter(const Positions& normals, const MeshTopology& topo,
                                   const UnilateralNormalParams& params, const Progress& progress = {},
                                   std::string_view stage = "unilateral normal filter");

// unilateral_normal_filter at each of `thresholds` (same iterations), as one bank: the first sweep
// reads every neighbour normal once for all thresholds (they all start from `normals`), the rest run
// per threshold. Bit for bit the separate filters' results; the uFND descriptor's eight filters.
std::vector<Positions> unilateral_normal_filter_bank(const Positions& normals, const MeshTopology& topo,
                                                     std::span<const double> thresholds, int iterations,
                                                     const Progress& progress = {},
                                                     std::string_view stage = "unilateral normal filters");

struct UnilateralDenoisingParams {
  UnilateralNormalParams normal;
  // 50 as in the public reference implementation of Sun 2007 (GuidedDenoising), not the paper's 10.
  VertexUpdateParams vertex{.iterations = 50};
};

// The two-stage Sun 2007 denoiser: filter the face normals, then fit the vertices to them.
VertexUpdateReport unilateral_denoising(Mesh& mesh, const MeshTopology& topo, const UnilateralDenoisingParams& params,
                                        const Progress& progress = {}, std::string_view stage = "unilateral");

}  // namespace medmesh::filters
