// Mean angular error θ̄ (docs/algorithms.md, "Metrics"): acos of n_f·n_gt in degrees, n_gt from the
// reference triangle nearest the result centroid (as for training pairs) or from the same face index.
#include "medmesh/metrics/normal_error.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::metrics {

namespace {
constexpr double kNoAngle = -1.0;  // marks faces without a normal on either side

double angle_deg(const Vec3& a, const Vec3& b) {
  if (a.isZero() || b.isZero()) return kNoAngle;
  return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

NormalErrorStats summarize(const std::vector<double>& angles) {
  NormalErrorStats s;
  double sum = 0, sum_sq = 0;
  for (double a : angles) {
    if (a == kNoAngle) continue;
    ++s.faces;
    sum += a;
    sum_sq += a * a;
  }
  if (s.faces > 0) {
    s.mean_deg = sum / static_cast<double>(s.faces);
    s.rms_deg = std::sqrt(sum_sq / static_cast<double>(s.faces));
  }
  return s;
}
}  // namespace

NormalErrorStats normal_error(const Mesh& result, const Mesh& reference) {
  return normal_error(result, reference, TriangleIndex(reference));
}

NormalErrorStats normal_error(const Mesh& result, const Mesh& reference, const TriangleIndex& reference_index) {
  const Positions n = face_normals(result);
  const Positions c = face_centroids(result);
  const Positions n_ref = face_normals(reference);
  const std::vector<ClosestPoint> nearest = reference_index.closest_points(c);
  std::vector<double> angles(result.num_faces());
  parallel_for(angles.size(), [&](std::size_t f) {
    angles[f] = angle_deg(n.row(static_cast<Eigen::Index>(f)), n_ref.row(nearest[f].face));
  });
  return summarize(angles);
}

NormalErrorStats normal_error_same_connectivity(const Mesh& result, const Mesh& reference) {
  if (result.num_faces() != reference.num_faces())
    throw Error(ErrorKind::InvalidArgument, "same-connectivity normal error needs equal face counts (" +
                                                std::to_string(result.num_faces()) + " vs " +
                                                std::to_string(reference.num_faces()) + ")");
  const Positions n = face_normals(result);
  const Positions n_ref = face_normals(reference);
  std::vector<double> angles(result.num_faces());
  parallel_for(angles.size(), [&](std::size_t f) {
    const auto i = static_cast<Eigen::Index>(f);
    angles[f] = angle_deg(n.row(i), n_ref.row(i));
  });
  return summarize(angles);
}

}  // namespace medmesh::metrics
