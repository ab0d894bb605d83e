#include "medmesh/staircase/slice_direction_estimation.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

#include <Eigen/Eigenvalues>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"
#include "medmesh/staircase/point_kdtree.hpp"

namespace medmesh::staircase {

std::vector<std::int32_t> feature_faces(const MeshTopology& topo, const std::vector<VertexClass>& classes) {
  const std::size_t m = topo.face_faces.rows();
  std::vector<std::uint8_t> mark(m, 0);
  for (std::size_t v = 0; v < classes.size() && v < topo.vertex_faces.rows(); ++v)
    if (is_feature(classes[v]))
      for (const auto f : topo.vertex_faces.row(v)) mark[static_cast<std::size_t>(f)] = 1;
  std::vector<std::int32_t> out;
  for (std::size_t f = 0; f < m; ++f)
    if (mark[f]) out.push_back(static_cast<std::int32_t>(f));
  return out;
}

namespace {

std::size_t count_perpendicular(const Positions& normals, std::span<const std::int32_t> faces, const Vec3& d,
                                double epsilon) {
  std::size_t count = 0;
  for (const auto f : faces)
    if (1.0 - std::abs(normals.row(f).dot(d)) < epsilon) ++count;
  return count;
}

// Principal axis of the facets perpendicular to d (eq. 3 with the same ε): the tread normals of
// the staircases are exactly ±slice axis, so their second-moment tensor pins the axis down.
Vec3 refine(const Positions& normals, std::span<const std::int32_t> faces, Vec3 d, const SliceDirectionParams& p) {
  for (int it = 0; it < p.refinement_iterations; ++it) {
    Eigen::Matrix3d t = Eigen::Matrix3d::Zero();
    for (const auto f : faces) {
      const Vec3 n = normals.row(f);
      if (1.0 - std::abs(n.dot(d)) < p.epsilon) t += n * n.transpose();
    }
    if (t.trace() <= 0.0) break;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(t);
    d = solver.eigenvectors().col(2).normalized();
  }
  return d;
}

Vec3 canonical_sign(const Vec3& d) {
  Eigen::Index largest = 0;
  d.cwiseAbs().maxCoeff(&largest);
  return d(largest) < 0.0 ? Vec3(-d) : d;
}

}  // namespace

SliceDirectionEstimate estimate_slice_direction(const Positions& normals, std::span<const std::int32_t> faces,
                                                const SliceDirectionParams& params) {
  if (!(params.density_radius > 0.0) || !(params.epsilon > 0.0) || params.max_samples < 1)
    throw Error(ErrorKind::InvalidArgument, "slice direction: radius, epsilon and max_samples must be positive");
  if (!(params.min_tread_share >= 0.0 && params.full_tread_share > params.min_tread_share))
    throw Error(ErrorKind::InvalidArgument, "slice direction: tread shares must satisfy 0 <= min < full");
  SliceDirectionEstimate out;
  out.feature_faces = faces.size();
  if (faces.empty()) return out;

  // Each sample enters with its antipode, so a tread's +d and −d normals pile into one density.
  const std::size_t stride = (faces.size() + params.max_samples - 1) / params.max_samples;
  std::vector<std::int32_t> sampled;
  for (std::size_t i = 0; i < faces.size(); i += stride) sampled.push_back(faces[i]);
  Positions points(static_cast<Eigen::Index>(2 * sampled.size()), 3);
  for (std::size_t i = 0; i < sampled.size(); ++i) {
    points.row(static_cast<Eigen::Index>(2 * i)) = normals.row(sampled[i]);
    points.row(static_cast<Eigen::Index>(2 * i + 1)) = -normals.row(sampled[i]);
  }
  const detail::PointKdTree tree(std::move(points));
  const std::size_t n = tree.size();
  std::vector<std::size_t> density(n, 0);
  parallel_for(
      n,
      [&](std::size_t i) {
        std::vector<std::pair<std::size_t, double>> hits;
        tree.within(tree.points().row(static_cast<Eigen::Index>(i)).transpose(), params.density_radius, hits);
        density[i] = hits.size();
      },
      256);
  const std::size_t max_density = *std::max_element(density.begin(), density.end());
  const double threshold = params.density_fraction * static_cast<double>(max_density);

  // Region growing from the densest unassigned sample over the dense samples within r.
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return density[a] > density[b]; });
  std::vector<std::int32_t> cluster(n, -1);
  std::vector<Vec3> centres;
  std::vector<std::pair<std::size_t, double>> hits;
  for (const std::size_t seed : order) {
    if (static_cast<double>(density[seed]) < threshold) break;
    if (cluster[seed] >= 0) continue;
    const auto id = static_cast<std::int32_t>(centres.size());
    Vec3 sum = Vec3::Zero();
    std::vector<std::size_t> stack{seed};
    cluster[seed] = id;
    while (!stack.empty()) {
      const std::size_t i = stack.back();
      stack.pop_back();
      const Vec3 p = tree.points().row(static_cast<Eigen::Index>(i));
      sum += p;
      tree.within(p, params.density_radius, hits);
      for (const auto& [j, dist] : hits)
        if (cluster[j] < 0 && static_cast<double>(density[j]) >= threshold) {
          cluster[j] = id;
          stack.push_back(j);
        }
    }
    // A cluster that wraps around the sphere has no meaningful centre.
    if (sum.norm() > 1e-9) centres.push_back(sum.normalized());
  }

  // Antipodal clusters give the same axis: score each axis once.
  const double same_axis = std::cos(std::asin(std::min(1.0, params.density_radius)));
  std::vector<Vec3> axes;
  for (const Vec3& c : centres)
    if (std::none_of(axes.begin(), axes.end(), [&](const Vec3& a) { return std::abs(a.dot(c)) > same_axis; }))
      axes.push_back(c);
  out.candidates = axes.size();
  if (axes.empty()) return out;

  std::vector<Vec3> refined(axes.size());
  std::vector<std::size_t> score(axes.size());
  parallel_for(
      axes.size(),
      [&](std::size_t i) {
        refined[i] = refine(normals, faces, axes[i], params);
        score[i] = count_perpendicular(normals, faces, refined[i], params.epsilon);
      },
      1);
  const std::size_t best = static_cast<std::size_t>(std::max_element(score.begin(), score.end()) - score.begin());
  out.direction = canonical_sign(refined[best]);
  out.perpendicular_faces = score[best];
  const double separated = std::cos(params.min_separation_deg * 3.14159265358979323846 / 180.0);
  for (std::size_t i = 0; i < axes.size(); ++i)
    if (std::abs(refined[i].dot(out.direction)) < separated)
      out.runner_up_faces = std::max(out.runner_up_faces, score[i]);

  const double separation =
      score[best] == 0 ? 0.0 : 1.0 - static_cast<double>(out.runner_up_faces) / static_cast<double>(score[best]);
  const double share = static_cast<double>(score[best]) / static_cast<double>(normals.rows());
  const double support =
      std::clamp((share - params.min_tread_share) / (params.full_tread_share - params.min_tread_share), 0.0, 1.0);
  out.confidence = std::clamp(separation * support, 0.0, 1.0);
  return out;
}

}  // namespace medmesh::staircase
