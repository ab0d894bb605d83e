// Surface distance (docs/algorithms.md, "Metrics"; the paper's Fig. 10; Sun et al. 2007 E_v), exact
// point-to-triangle distances from vertices plus area-uniform samples (default 100k per mesh).
#include "medmesh/metrics/surface_distance.hpp"

#include <algorithm>
#include <cmath>

#include "medmesh/error.hpp"
#include "medmesh/metrics/surface_sampling.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::metrics {

std::vector<double> distances_to(const Positions& points, const TriangleIndex& surface) {
  const std::vector<ClosestPoint> hits = surface.closest_points(points);
  std::vector<double> d(hits.size());
  for (std::size_t i = 0; i < hits.size(); ++i) d[i] = hits[i].distance;
  return d;
}

DistanceStats summarize_distances(std::span<const double> distances) {
  DistanceStats s;
  s.count = distances.size();
  if (distances.empty()) return s;
  double sum = 0, sum_sq = 0;
  for (double d : distances) {
    sum += d;
    sum_sq += d * d;
    s.max = std::max(s.max, d);
  }
  const auto n = static_cast<double>(distances.size());
  s.mean = sum / n;
  s.rms = std::sqrt(sum_sq / n);
  // Nearest-rank percentile: the smallest value with at least 95 % of the samples at or below it.
  std::vector<double> sorted(distances.begin(), distances.end());
  const auto rank = static_cast<std::size_t>(std::ceil(0.95 * n)) - 1;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(rank), sorted.end());
  s.p95 = sorted[rank];
  return s;
}

double vertex_error(const Mesh& mesh, std::span<const double> vertex_distances) {
  if (vertex_distances.size() != mesh.num_vertices())
    throw Error(ErrorKind::InvalidArgument, "vertex_error needs one distance per vertex");
  const Eigen::VectorXd area = face_areas(mesh);
  double weighted = 0;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    double sq = 0;
    for (int k = 0; k < 3; ++k) sq += std::pow(vertex_distances[mesh.faces(f, k)], 2);
    weighted += area(f) * sq;  // Σ_v (Σ_{f∋v} A_f) d_v², regrouped by face
  }
  const double total = area.sum();
  return total > 0 ? std::sqrt(weighted / (3 * total)) : 0.0;
}

DistanceHistogram distance_histogram(std::span<const double> distances, int bins, double max_mm) {
  if (bins < 1) throw Error(ErrorKind::InvalidArgument, "histogram needs at least one bin");
  double upper = max_mm;
  if (!(upper > 0)) upper = distances.empty() ? 0.0 : *std::max_element(distances.begin(), distances.end());
  if (!(upper > 0)) upper = 1.0;  // all distances zero: any positive range puts them in bin 0
  DistanceHistogram h;
  h.edges.resize(bins + 1);
  for (int b = 0; b <= bins; ++b) h.edges[b] = upper * b / bins;
  h.percent.assign(bins, 0.0);
  for (double d : distances) h.percent[std::min(bins - 1, static_cast<int>(d / upper * bins))] += 1.0;
  if (!distances.empty())
    for (double& p : h.percent) p *= 100.0 / static_cast<double>(distances.size());
  return h;
}

namespace {
// Vertices first (so the first n distances are the vertex distances), then the samples.
Positions distance_points(const Mesh& mesh, const SurfaceDistanceParams& params, std::uint64_t seed) {
  Positions points(static_cast<Eigen::Index>(mesh.num_vertices() + params.samples), 3);
  points.topRows(mesh.vertices.rows()) = mesh.vertices;
  points.bottomRows(static_cast<Eigen::Index>(params.samples)) = sample_surface(mesh, params.samples, seed);
  return points;
}
}  // namespace

SurfaceDistanceReport surface_distance(const Mesh& result, const Mesh& reference, const SurfaceDistanceParams& params,
                                       const Progress& progress) {
  progress.report("distance: indexing", 0.0);
  const auto [result_index, reference_index] = triangle_indexes(result, reference);
  return surface_distance(result, result_index, reference, reference_index, params, progress);
}

SurfaceDistanceReport surface_distance(const Mesh& result, const TriangleIndex& result_index, const Mesh& reference,
                                       const TriangleIndex& reference_index, const SurfaceDistanceParams& params,
                                       const Progress& progress) {
  progress.report("distance: result to reference", 0.1);
  const auto forward = distances_to(distance_points(result, params, params.seed), reference_index);
  progress.report("distance: reference to result", 0.55);
  // A different seed for the second mesh keeps the two sample streams independent.
  const auto backward = distances_to(distance_points(reference, params, params.seed + 1), result_index);
  progress.report("distance: statistics", 0.95);

  SurfaceDistanceReport r;
  r.result_to_reference = summarize_distances(forward);
  r.reference_to_result = summarize_distances(backward);
  std::vector<double> both;
  both.reserve(forward.size() + backward.size());
  both.insert(both.end(), forward.begin(), forward.end());
  both.insert(both.end(), backward.begin(), backward.end());
  r.symmetric = summarize_distances(both);
  const std::span<const double> vertex_d(forward.data(), result.num_vertices());
  r.e_v = vertex_error(result, vertex_d);
  r.vertex_histogram = distance_histogram(vertex_d, params.histogram_bins, params.histogram_max_mm);
  return r;
}

}  // namespace medmesh::metrics
