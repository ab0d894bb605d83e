#include "medmesh/staircase/staircase_laplacian.hpp"

#include <algorithm>
#include <cmath>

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

double estimate_slice_stretch(const Mesh& mesh, const MeshTopology& topo, const Vec3& direction) {
  if (!(std::abs(direction.norm() - 1.0) < 1e-6))
    throw Error(ErrorKind::InvalidArgument, "slice direction must be a unit vector");
  const std::size_t n = mesh.num_vertices();
  if (n < 8) return 1.0;
  std::vector<double> t(n);
  for (std::size_t v = 0; v < n; ++v) t[v] = mesh.vertices.row(static_cast<Eigen::Index>(v)).dot(direction);
  std::vector<double> sorted = t;
  std::sort(sorted.begin(), sorted.end());
  const double extent = sorted.back() - sorted.front();
  if (!(extent > 0.0)) return 1.0;
  const double tol = 1e-6 * extent;  // MC places vertices at exact edge midpoints, up to round-off
  std::vector<double> gaps;
  for (std::size_t i = 1; i < n; ++i)
    if (sorted[i] - sorted[i - 1] > tol) gaps.push_back(sorted[i] - sorted[i - 1]);
  // A lattice has many vertices per level; a smoothed mesh has about one.
  if (gaps.empty() || gaps.size() + 1 > n / 8) return 1.0;
  std::vector<double> by_size = gaps;
  std::nth_element(by_size.begin(), by_size.begin() + static_cast<std::ptrdiff_t>(by_size.size() / 2), by_size.end());
  const double half_step = by_size[by_size.size() / 2];
  for (const double g : gaps)  // every gap a whole number of half steps (an empty level doubles one)
    if (std::abs(g / half_step - std::round(g / half_step)) > 1e-3) return 1.0;
  std::vector<double> in_level;
  for (std::size_t v = 0; v < n; ++v)
    for (const auto u : topo.vertex_vertices.row(v))
      if (static_cast<std::size_t>(u) > v && std::abs(t[static_cast<std::size_t>(u)] - t[v]) <= tol)
        in_level.push_back((mesh.vertices.row(u) - mesh.vertices.row(static_cast<Eigen::Index>(v))).norm());
  if (in_level.empty()) return 1.0;
  std::nth_element(in_level.begin(), in_level.begin() + static_cast<std::ptrdiff_t>(in_level.size() / 2),
                   in_level.end());
  const double stretch = in_level[in_level.size() / 2] / (2.0 * half_step);
  return stretch > 0.0 && stretch < 0.9 ? stretch : 1.0;
}

namespace {

// Positions with the component along `axis` scaled by `stretch` (the frame of the cotangents).
void squeeze(const Positions& x, const Vec3& axis, double stretch, Positions& out) {
  out = x;
  const Eigen::VectorXd along = x * axis;
  out.noalias() += (stretch - 1.0) * along * axis.transpose();
}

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
  for (int it = 0; it < 8; ++it) {  // thin tubes need more than 3 Newton steps to reach 1e-9
    const double missing = target - signed_volume(mesh);
    if (std::abs(missing) <= 1e-9 * std::abs(target)) break;
    const Positions g = volume_gradient(mesh, topo);
    double slope = 0.0;
    for (std::size_t v = 0; v < lambda.size(); ++v) slope += lambda[v] * g.row(static_cast<Eigen::Index>(v)).norm();
    if (!(slope > 0.0)) break;
    const double delta = missing / slope;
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
  // A plain flag and vector: GCC 12 misreports an optional<Vec3> copy as maybe-uninitialised.
  const bool has_axis = params.slice_direction || mesh.slice_direction;
  Vec3 axis = has_axis ? (params.slice_direction ? *params.slice_direction : *mesh.slice_direction) : Vec3::UnitZ();
  if (!(axis.norm() > 1e-12)) throw Error(ErrorKind::InvalidArgument, "slice direction must be a non-zero vector");
  axis.normalize();
  if (!(params.slice_stretch >= 0.0)) throw Error(ErrorKind::InvalidArgument, "slice_stretch must be >= 0");
  if (has_axis && params.weighting == filters::LaplacianWeighting::Cotangent)
    report.slice_stretch = params.slice_stretch > 0.0 ? params.slice_stretch : estimate_slice_stretch(mesh, topo, axis);
  std::vector<double> weights;
  Positions next, frame;
  for (int it = 0; it < params.iterations; ++it) {
    if (report.slice_stretch != 1.0) squeeze(mesh.vertices, axis, report.slice_stretch, frame);
    report.uniform_fallback_rows += filters::laplacian_weights(report.slice_stretch != 1.0 ? frame : mesh.vertices,
                                                               mesh.faces, topo, params.weighting, params.cot, weights);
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
