// Discrete mean curvature (docs/algorithms.md, "Metrics"): H_i = ‖K(x_i)‖/2 with
// K(x_i) = (1/2A_mixed) Σ_j (cot α_ij + cot β_ij)(x_i − x_j) (Meyer et al. 2003, eq. 8 and Fig. 4).
#include "medmesh/metrics/mean_curvature.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <tbb/parallel_sort.h>

namespace medmesh::metrics {

namespace {
// Vertices on an edge that is not shared by exactly two faces: the Laplacian there does not
// approximate curvature.
std::vector<std::uint8_t> open_or_nonmanifold_vertices(const Mesh& mesh) {
  std::vector<std::uint64_t> edges;
  edges.reserve(3 * mesh.num_faces());
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint32_t>(mesh.faces(f, k));
      const auto b = static_cast<std::uint32_t>(mesh.faces(f, (k + 1) % 3));
      edges.push_back(std::uint64_t{std::min(a, b)} << 32 | std::max(a, b));
    }
  tbb::parallel_sort(edges.begin(), edges.end());
  std::vector<std::uint8_t> flagged(mesh.num_vertices(), 0);
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    if (j - i != 2) flagged[edges[i] >> 32] = flagged[edges[i] & 0xffffffffu] = 1;
    i = j;
  }
  return flagged;
}
}  // namespace

Eigen::VectorXd mean_curvature(const Mesh& mesh) {
  const auto nv = mesh.vertices.rows();
  Positions laplacian = Positions::Zero(nv, 3);
  Eigen::VectorXd mixed_area = Eigen::VectorXd::Zero(nv);
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const int idx[3] = {mesh.faces(f, 0), mesh.faces(f, 1), mesh.faces(f, 2)};
    const Vec3 x[3] = {mesh.vertices.row(idx[0]), mesh.vertices.row(idx[1]), mesh.vertices.row(idx[2])};
    const double double_area = (x[1] - x[0]).cross(x[2] - x[0]).norm();
    if (!(double_area > 0)) continue;  // no angles, no area: contributes nothing
    double cot[3];
    int obtuse = -1;
    for (int k = 0; k < 3; ++k) {
      const Vec3 u = x[(k + 1) % 3] - x[k], v = x[(k + 2) % 3] - x[k];
      cot[k] = u.dot(v) / double_area;  // |u × v| is the same for every corner
      if (u.dot(v) < 0) obtuse = k;
    }
    for (int k = 0; k < 3; ++k) {  // the edge opposite corner k carries cot[k]
      const int i = (k + 1) % 3, j = (k + 2) % 3;
      const Vec3 e = x[j] - x[i];
      laplacian.row(idx[i]) += cot[k] * e;
      laplacian.row(idx[j]) -= cot[k] * e;
    }
    const double area = 0.5 * double_area;
    for (int k = 0; k < 3; ++k) {
      double a;
      if (obtuse < 0) {  // Voronoi region: (|PR|² cot Q + |PQ|² cot R) / 8
        const int q = (k + 1) % 3, r = (k + 2) % 3;
        a = ((x[r] - x[k]).squaredNorm() * cot[q] + (x[q] - x[k]).squaredNorm() * cot[r]) / 8.0;
      } else {
        a = obtuse == k ? area / 2 : area / 4;
      }
      mixed_area(idx[k]) += a;
    }
  }
  const auto flagged = open_or_nonmanifold_vertices(mesh);
  Eigen::VectorXd h(nv);
  for (Eigen::Index v = 0; v < nv; ++v)
    h(v) = flagged[v] || !(mixed_area(v) > 0) ? std::numeric_limits<double>::quiet_NaN()
                                              : laplacian.row(v).norm() / (2.0 * mixed_area(v)) / 2.0;
  return h;
}

double smoothness_rms(const Mesh& mesh) {
  const Eigen::VectorXd h = mean_curvature(mesh);
  double sum_sq = 0;
  std::size_t n = 0;
  for (Eigen::Index v = 0; v < h.size(); ++v)
    if (std::isfinite(h(v))) {
      sum_sq += h(v) * h(v);
      ++n;
    }
  return n > 0 ? std::sqrt(sum_sq / static_cast<double>(n)) : 0.0;
}

}  // namespace medmesh::metrics
