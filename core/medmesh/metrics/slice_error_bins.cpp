// Error binned by slice height and orientation: one closest-point query per reference vertex
// (CGAL AABB tree, TriangleIndex::closest_points), accumulated per bin.
#include "medmesh/metrics/slice_error_bins.hpp"

#include <algorithm>
#include <cmath>

namespace medmesh::metrics {

SliceGrid slice_grid(const MaskVolume& mask) {
  const int axis = mask.slice_axis();
  SliceGrid g;
  g.direction = mask.slice_direction();
  g.spacing_mm = mask.spacing()[axis];
  g.origin_mm = mask.voxel_to_world.block<3, 1>(0, 3).dot(g.direction);
  return g;
}

SliceErrorBins slice_error_bins(const TriangleIndex& result_index, const Mesh& reference, const SliceGrid& grid) {
  const Positions normals = vertex_normals(reference);
  const std::size_t n = reference.num_vertices();
  const std::vector<ClosestPoint> hits = result_index.closest_points(reference.vertices);
  SliceErrorBins bins;
  std::array<double, SliceErrorBins::kHeightBins> height_sum{};
  std::array<double, 4> orientation_sum{};
  for (std::size_t v = 0; v < n; ++v) {
    const Vec3 p = reference.vertices.row(static_cast<Eigen::Index>(v)).transpose();
    const double s = (p.dot(grid.direction) - grid.origin_mm) / grid.spacing_mm;
    const double t = std::abs(s - std::round(s));  // 0 on a kept slice, 0.5 half-way
    const auto hb = std::min<std::size_t>(static_cast<std::size_t>(t / 0.5 * SliceErrorBins::kHeightBins),
                                          SliceErrorBins::kHeightBins - 1);
    height_sum[hb] += hits[v].distance;
    ++bins.height_count[hb];
    const double c = std::abs(normals.row(static_cast<Eigen::Index>(v)).dot(grid.direction.transpose()));
    std::size_t ob = 0;
    while (ob + 1 < 4 && c >= SliceErrorBins::kOrientationEdges[ob + 1]) ++ob;
    orientation_sum[ob] += hits[v].distance;
    ++bins.orientation_count[ob];
  }
  for (std::size_t b = 0; b < SliceErrorBins::kHeightBins; ++b)
    bins.height_mean[b] = bins.height_count[b] ? height_sum[b] / double(bins.height_count[b]) : 0.0;
  for (std::size_t b = 0; b < 4; ++b)
    bins.orientation_mean[b] = bins.orientation_count[b] ? orientation_sum[b] / double(bins.orientation_count[b]) : 0.0;
  return bins;
}

nlohmann::json to_json(const SliceErrorBins& bins) {
  nlohmann::json height = nlohmann::json::array(), orientation = nlohmann::json::array();
  for (std::size_t b = 0; b < SliceErrorBins::kHeightBins; ++b)
    height.push_back({{"t_from", 0.5 * double(b) / SliceErrorBins::kHeightBins},
                      {"t_to", 0.5 * double(b + 1) / SliceErrorBins::kHeightBins},
                      {"mean", bins.height_mean[b]},
                      {"vertices", bins.height_count[b]}});
  for (std::size_t b = 0; b < 4; ++b)
    orientation.push_back({{"abs_n_dot_d_from", SliceErrorBins::kOrientationEdges[b]},
                           {"abs_n_dot_d_to", SliceErrorBins::kOrientationEdges[b + 1]},
                           {"mean", bins.orientation_mean[b]},
                           {"vertices", bins.orientation_count[b]}});
  return {{"by_height", height}, {"by_orientation", orientation}};
}

}  // namespace medmesh::metrics
