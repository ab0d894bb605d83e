// Triangle quality (docs/algorithms.md, "Metrics"; the paper's Fig. 11): q = 2r/R, the reciprocal of Verdict's
// radius ratio, in 0.1 bins with the share below 0.2, and q' = 4√3A/(a²+b²+c²).
#include "medmesh/metrics/aspect_ratio.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "medmesh/parallel.hpp"

namespace medmesh::metrics {

double radius_ratio(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double la = (b - c).norm(), lb = (c - a).norm(), lc = (a - b).norm();
  const double denom = la * lb * lc;
  if (!(denom > 0)) return 0.0;
  // Rounding can make a factor slightly negative for collinear corners.
  const double q = (lb + lc - la) * (lc + la - lb) * (la + lb - lc) / denom;
  return std::clamp(q, 0.0, 1.0);
}

double shape_measure(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double sum_sq = (b - c).squaredNorm() + (c - a).squaredNorm() + (a - b).squaredNorm();
  if (!(sum_sq > 0)) return 0.0;
  const double area = 0.5 * (b - a).cross(c - a).norm();
  return std::clamp(4.0 * std::sqrt(3.0) * area / sum_sq, 0.0, 1.0);
}

AspectRatioReport aspect_ratio(const Mesh& mesh) {
  AspectRatioReport r;
  const auto nf = mesh.num_faces();
  if (nf == 0) return r;
  std::vector<double> q(nf), q_prime(nf);
  parallel_for(nf, [&](std::size_t f) {
    const auto i = static_cast<Eigen::Index>(f);
    const Vec3 a = mesh.vertices.row(mesh.faces(i, 0));
    const Vec3 b = mesh.vertices.row(mesh.faces(i, 1));
    const Vec3 c = mesh.vertices.row(mesh.faces(i, 2));
    q[f] = radius_ratio(a, b, c);
    q_prime[f] = shape_measure(a, b, c);
  });
  std::size_t below = 0;
  double sum_q = 0, sum_q_prime = 0;
  r.min_q = 1.0;
  for (std::size_t f = 0; f < nf; ++f) {
    r.histogram_percent[std::min(9, static_cast<int>(q[f] * 10))] += 1.0;
    below += q[f] < 0.2;
    sum_q += q[f];
    sum_q_prime += q_prime[f];
    r.min_q = std::min(r.min_q, q[f]);
  }
  const auto n = static_cast<double>(nf);
  for (double& p : r.histogram_percent) p *= 100.0 / n;
  r.share_below_0_2 = static_cast<double>(below) / n;
  r.mean_q = sum_q / n;
  r.mean_q_prime = sum_q_prime / n;
  return r;
}

}  // namespace medmesh::metrics
