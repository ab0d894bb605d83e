#include "medmesh/staircase/staircase_laplacian.hpp"

#include <algorithm>
#include <cmath>

#include "medmesh/error.hpp"
#include "medmesh/filters/flip_guard.hpp"
#include "medmesh/filters/laplacian_smoothing.hpp"
#include "medmesh/filters/volume_restore.hpp"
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
      lambda[v] = params.local_floor + (1.0 - params.local_floor) * std::max(0.0, 1.0 - d[v] / params.local_radius_mm);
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
    if (params.guard_flips)
      report.reverted_vertices += filters::revert_flipped_faces(mesh.vertices, mesh.faces, face_normals(mesh), next);
    mesh.vertices.swap(next);
    progress.report("staircase laplacian", static_cast<double>(it + 1) / params.iterations);
  }
  if (params.restore_volume) report.volume_offset_mm = filters::restore_volume(mesh, topo, input_volume, lambda);
  return report;
}

}  // namespace medmesh::staircase
