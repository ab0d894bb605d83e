#include "medmesh/staircase/staircase_laplacian.hpp"

#include <algorithm>

#include "medmesh/error.hpp"
#include "medmesh/filters/laplacian_smoothing.hpp"
#include "medmesh/parallel.hpp"
#include "medmesh/staircase/point_kdtree.hpp"

namespace medmesh::staircase {

std::vector<double> staircase_step_weights(const Positions& vertices, std::span<const std::uint8_t> staircase,
                                           const StaircaseLaplacianParams& params, double* d_max_out) {
  if (staircase.size() != static_cast<std::size_t>(vertices.rows()))
    throw Error(ErrorKind::InvalidArgument, "staircase flags need one entry per vertex");
  if (params.falloff == StaircaseFalloff::Local &&
      (!(params.local_radius_mm > 0.0) || params.local_floor < 0.0 || params.local_floor > 1.0))
    throw Error(ErrorKind::InvalidArgument, "local falloff needs a positive radius and a floor in [0, 1]");
  const std::size_t n = staircase.size();
  std::vector<double> lambda(n, 0.0);
  if (d_max_out) *d_max_out = 0.0;
  const auto count = static_cast<Eigen::Index>(std::count(staircase.begin(), staircase.end(), 1));
  if (count == 0) return lambda;
  Positions points(count, 3);
  Eigen::Index next = 0;
  for (std::size_t v = 0; v < n; ++v)
    if (staircase[v]) points.row(next++) = vertices.row(static_cast<Eigen::Index>(v));
  const detail::PointKdTree tree(std::move(points));
  std::vector<double> d(n, 0.0);
  parallel_for(n, [&](std::size_t v) {
    d[v] = staircase[v] ? 0.0 : tree.nearest_distance(vertices.row(static_cast<Eigen::Index>(v)).transpose());
  });
  const double d_max = *std::max_element(d.begin(), d.end());
  if (d_max_out) *d_max_out = d_max;
  for (std::size_t v = 0; v < n; ++v) {
    if (params.falloff == StaircaseFalloff::Global)
      lambda[v] = d_max > 0.0 ? 1.0 - d[v] / d_max : 1.0;
    else
      lambda[v] = params.local_floor +
                  (1.0 - params.local_floor) * std::max(0.0, 1.0 - d[v] / params.local_radius_mm);
  }
  return lambda;
}

namespace {

// Undoes the step at every corner of a face whose normal turned by more than 90°, repeating
// until no face flips (reverting can flip a neighbour). Returns how many vertices were reverted.
std::size_t revert_flips(const Positions& before, const Triangles& faces, const Positions& old_normals,
                         Positions& after) {
  const auto m = static_cast<std::size_t>(faces.rows());
  std::vector<std::uint8_t> reverted(static_cast<std::size_t>(after.rows()), 0);
  std::size_t total = 0;
  std::vector<std::uint8_t> flipped(m, 0);
  for (;;) {
    parallel_for(m, [&](std::size_t f) {
      const auto row = faces.row(static_cast<Eigen::Index>(f));
      const Vec3 a = after.row(row(0)), b = after.row(row(1)), c = after.row(row(2));
      const Vec3 old = old_normals.row(static_cast<Eigen::Index>(f));
      flipped[f] = old.squaredNorm() > 0.0 && (b - a).cross(c - a).dot(old) <= 0.0;
    });
    std::size_t newly = 0;
    for (std::size_t f = 0; f < m; ++f) {
      if (!flipped[f]) continue;
      for (int k = 0; k < 3; ++k) {
        const auto v = static_cast<std::size_t>(faces(static_cast<Eigen::Index>(f), k));
        if (reverted[v]) continue;
        after.row(static_cast<Eigen::Index>(v)) = before.row(static_cast<Eigen::Index>(v));
        reverted[v] = 1;
        ++newly;
      }
    }
    if (newly == 0) return total;
    total += newly;
  }
}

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

// Newton steps on δ for V(x + δ λ_v n_v) = target; returns the total offset.
double restore_volume(Mesh& mesh, const MeshTopology& topo, const std::vector<double>& lambda, double target) {
  double total = 0.0;
  for (int it = 0; it < 3; ++it) {
    const Positions g = volume_gradient(mesh, topo);
    double slope = 0.0;
    for (std::size_t v = 0; v < lambda.size(); ++v) slope += lambda[v] * g.row(static_cast<Eigen::Index>(v)).norm();
    if (!(slope > 0.0)) break;
    const double delta = (target - signed_volume(mesh)) / slope;
    for (std::size_t v = 0; v < lambda.size(); ++v) {
      const double norm = g.row(static_cast<Eigen::Index>(v)).norm();
      if (norm > 0.0)
        mesh.vertices.row(static_cast<Eigen::Index>(v)) += delta * lambda[v] / norm * g.row(static_cast<Eigen::Index>(v));
    }
    total += delta;
  }
  return total;
}

}  // namespace

StaircaseLaplacianReport staircase_laplacian(Mesh& mesh, const MeshTopology& topo,
                                             const StaircaseLaplacianParams& params,
                                             const std::vector<std::uint8_t>& staircase_vertices,
                                             const Progress& progress) {
  if (params.iterations < 0) throw Error(ErrorKind::InvalidArgument, "iterations must be non-negative");
  StaircaseLaplacianReport report;
  report.staircase_vertices =
      static_cast<std::size_t>(std::count(staircase_vertices.begin(), staircase_vertices.end(), 1));
  const std::vector<double> lambda = staircase_step_weights(mesh.vertices, staircase_vertices, params, &report.d_max);
  if (report.staircase_vertices == 0) return report;
  const std::span<const std::uint8_t> fixed =
      params.fix_boundary ? std::span<const std::uint8_t>(topo.boundary_vertex) : std::span<const std::uint8_t>();
  const double input_volume = signed_volume(mesh);
  std::vector<double> weights;
  Positions next;
  for (int it = 0; it < params.iterations; ++it) {
    report.uniform_fallback_rows +=
        filters::laplacian_weights(mesh.vertices, mesh.faces, topo, params.weighting, params.cot, weights);
    filters::laplacian_step(mesh.vertices, topo, weights, 1.0, lambda, fixed, next);
    if (params.guard_flips) report.reverted_vertices += revert_flips(mesh.vertices, mesh.faces, face_normals(mesh), next);
    mesh.vertices.swap(next);
    progress.report("staircase laplacian", static_cast<double>(it + 1) / params.iterations);
  }
  const bool closed = std::find(topo.boundary_vertex.begin(), topo.boundary_vertex.end(), 1) == topo.boundary_vertex.end();
  if (params.restore_volume && closed && input_volume > 0.0)
    report.volume_offset_mm = restore_volume(mesh, topo, lambda, input_volume);
  return report;
}

}  // namespace medmesh::staircase
