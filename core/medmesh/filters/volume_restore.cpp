#include "medmesh/filters/volume_restore.hpp"

#include <algorithm>
#include <cmath>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::filters {

namespace {

// Gradient of the enclosed volume with respect to each vertex, (1/6) Σ_f x_b × x_c over its faces
// (x_b, x_c the face's next corners in order): the area-weighted outward normal, over 3.
Positions volume_gradient(const Mesh& mesh, const MeshTopology& topo) {
  Positions g = Positions::Zero(mesh.vertices.rows(), 3);
  parallel_for(mesh.num_vertices(), [&](std::size_t v) {
    Vec3 sum = Vec3::Zero();
    for (const auto f : topo.vertex_faces.row(v)) {
      int k = 0;
      while (static_cast<std::size_t>(mesh.faces(f, k)) != v && k < 2) ++k;
      const Vec3 b = mesh.vertices.row(mesh.faces(f, (k + 1) % 3)), c = mesh.vertices.row(mesh.faces(f, (k + 2) % 3));
      sum += b.cross(c);
    }
    g.row(static_cast<Eigen::Index>(v)) = sum.transpose() / 6.0;
  });
  return g;
}

}  // namespace

double restore_volume(Mesh& mesh, const MeshTopology& topo, double target_volume, std::span<const double> weights) {
  const auto n = static_cast<Eigen::Index>(mesh.num_vertices());
  if (!weights.empty() && weights.size() != mesh.num_vertices())
    throw Error(ErrorKind::InvalidArgument, "restore_volume: one weight per vertex is needed");
  if (!(target_volume > 0.0) ||
      std::any_of(topo.boundary_vertex.begin(), topo.boundary_vertex.end(), [](std::uint8_t b) { return b != 0; }))
    return 0.0;
  const auto weight = [&](Eigen::Index v) { return weights.empty() ? 1.0 : weights[static_cast<std::size_t>(v)]; };
  double total = 0.0;
  for (int it = 0; it < 8; ++it) {  // thin tubes need more than 3 Newton steps to reach 1e-9
    const double missing = target_volume - signed_volume(mesh);
    if (std::abs(missing) <= 1e-9 * target_volume) break;
    const Positions g = volume_gradient(mesh, topo);
    double slope = 0.0;
    for (Eigen::Index v = 0; v < n; ++v) slope += weight(v) * g.row(v).norm();
    if (!(slope > 0.0)) break;
    const double delta = missing / slope;
    for (Eigen::Index v = 0; v < n; ++v) {
      const double norm = g.row(v).norm();
      if (norm > 0.0) mesh.vertices.row(v) += delta * weight(v) / norm * g.row(v);
    }
    total += delta;
  }
  return total;
}

}  // namespace medmesh::filters
