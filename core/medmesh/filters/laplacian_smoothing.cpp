#include "medmesh/filters/laplacian_smoothing.hpp"

#include <vector>

#include "medmesh/parallel.hpp"

namespace medmesh::filters {

void laplacian_step(const Positions& x, const MeshTopology& topo, std::span<const double> weights, double lambda,
                    std::span<const double> step_weights, std::span<const std::uint8_t> fixed, Positions& next) {
  const Csr& vv = topo.vertex_vertices;
  next.resize(x.rows(), 3);
  parallel_for(vv.rows(), [&](std::size_t v) {
    const std::size_t begin = static_cast<std::size_t>(vv.offsets[v]);
    const std::size_t end = static_cast<std::size_t>(vv.offsets[v + 1]);
    if (begin == end || (!fixed.empty() && fixed[v])) {
      next.row(v) = x.row(v);
      return;
    }
    Vec3 p = Vec3::Zero();
    for (std::size_t e = begin; e < end; ++e) p += weights[e] * x.row(vv.indices[e]).transpose();
    const double step = step_weights.empty() ? lambda : lambda * step_weights[v];
    next.row(v) = x.row(v) + step * (p.transpose() - x.row(v));
  });
}

void laplacian_smoothing(Mesh& mesh, const MeshTopology& topo, const LaplacianParams& params,
                         std::span<const double> step_weights, const Progress& progress, std::string_view stage) {
  const std::span<const std::uint8_t> fixed =
      params.fix_boundary ? std::span<const std::uint8_t>(topo.boundary_vertex) : std::span<const std::uint8_t>();
  std::vector<double> weights;
  Positions next;
  for (int it = 0; it < params.iterations; ++it) {
    if (it == 0 || params.weighting == LaplacianWeighting::Cotangent)
      laplacian_weights(mesh.vertices, mesh.faces, topo, params.weighting, params.cot, weights);
    laplacian_step(mesh.vertices, topo, weights, params.lambda, step_weights, fixed, next);
    mesh.vertices.swap(next);
    progress.report(stage, static_cast<double>(it + 1) / params.iterations);
  }
}

}  // namespace medmesh::filters
