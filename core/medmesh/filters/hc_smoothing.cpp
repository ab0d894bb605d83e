// Measured divergence of the cotangent variant (tests/filters_hc_test.cpp, a voxelised sphere):
// cotangent weights vanish on the diagonal edges of the MC/voxel grid, so the neighbour-average
// operator W gets eigenvalues near −1; one HC step maps such a mode by μ − (β + (1−β)μ)(μ − 1)
// ≈ −2.2 at μ = −0.99, so the checkerboard grows and the normal error rises above the input's.
// With uniform weights μ ≥ −0.5 and the factor stays ≈ −0.8: HC converges (Vollmer's original).
#include "medmesh/filters/hc_smoothing.hpp"

#include <vector>

#include "medmesh/parallel.hpp"

namespace medmesh::filters {

void hc_smoothing(Mesh& mesh, const MeshTopology& topo, const HcParams& params,
                  std::span<const double> step_weights, const Progress& progress,
                  std::string_view stage) {
  const Positions original = mesh.vertices;
  const std::size_t n = mesh.num_vertices();
  std::vector<double> weights;
  Positions p, b, b_mean;
  for (int it = 0; it < params.iterations; ++it) {
    if (it == 0 || params.weighting == LaplacianWeighting::Cotangent)
      laplacian_weights(mesh.vertices, mesh.faces, topo, params.weighting, params.cot, weights);
    const Positions& q = mesh.vertices;
    neighbour_average(q, topo, weights, p);
    // A fixed vertex averages to itself, so its b is 0 and it pushes its neighbours by nothing.
    const auto is_fixed = [&](std::size_t v) { return params.fix_boundary && topo.boundary_vertex[v]; };
    parallel_for(n, [&](std::size_t v) {
      if (is_fixed(v)) p.row(v) = q.row(v);
    });
    b = p - (params.alpha * original + (1.0 - params.alpha) * q);
    neighbour_average(b, topo, weights, b_mean);
    parallel_for(n, [&](std::size_t v) {
      if (is_fixed(v)) return;
      const Eigen::RowVector3d moved =
          p.row(v) - (params.beta * b.row(v) + (1.0 - params.beta) * b_mean.row(v));
      const double s = step_weights.empty() ? 1.0 : step_weights[v];
      p.row(v) = q.row(v) + s * (moved - q.row(v));
    });
    mesh.vertices.swap(p);
    progress.report(stage, static_cast<double>(it + 1) / params.iterations);
  }
}

}  // namespace medmesh::filters
