#include "medmesh/filters/taubin_smoothing.hpp"

#include <vector>

#include "medmesh/filters/laplacian_smoothing.hpp"

namespace medmesh::filters {

void taubin_smoothing(Mesh& mesh, const MeshTopology& topo, const TaubinParams& params,
                      std::span<const double> step_weights, const Progress& progress, std::string_view stage) {
  const std::span<const std::uint8_t> fixed =
      params.fix_boundary ? std::span<const std::uint8_t>(topo.boundary_vertex) : std::span<const std::uint8_t>();
  const bool cotangent = params.weighting == LaplacianWeighting::Cotangent;
  std::vector<double> weights;
  Positions next;
  for (int it = 0; it < params.iterations; ++it) {
    for (const double factor : {params.lambda, params.mu}) {
      // The Laplacian is recomputed between the two passes (Taubin's definition).
      if ((it == 0 && factor == params.lambda) || cotangent)
        laplacian_weights(mesh.vertices, mesh.faces, topo, params.weighting, params.cot, weights);
      laplacian_step(mesh.vertices, topo, weights, factor, step_weights, fixed, next);
      mesh.vertices.swap(next);
    }
    progress.report(stage, static_cast<double>(it + 1) / params.iterations);
  }
}

}  // namespace medmesh::filters
