#include "medmesh/filters/unilateral_normal_filter.hpp"

#include <algorithm>
#include <array>
#include <utility>

#include "medmesh/filters/face_normal_iteration.hpp"

namespace medmesh::filters {

namespace {

double unilateral_weight(double cosine, double threshold) {
  return cosine > threshold ? (cosine - threshold) * (cosine - threshold) : 0.0;
}

// Σ_j w_ij n_j over N_V(i) ∪ {i}, unnormalised; the centre face weighs (1 − T)² for a unit normal.
Vec3 unilateral_sum(std::size_t i, const Positions& n, const MeshTopology& topo, double threshold) {
  const Vec3 ni = n.row(i);
  Vec3 sum = unilateral_weight(ni.dot(ni), threshold) * ni;
  for (const auto j : topo.face_faces.row(i)) {
    const Vec3 nj = n.row(j);
    sum += unilateral_weight(ni.dot(nj), threshold) * nj;
  }
  return sum;
}

}  // namespace

Positions unilateral_normal_filter(const Positions& normals, const MeshTopology& topo,
                                   const UnilateralNormalParams& params, const Progress& progress,
                                   std::string_view stage) {
  return iterate_face_normals(normals, params.iterations, progress, stage, [&](std::size_t i, const Positions& n) {
    return unilateral_sum(i, n, topo, params.threshold);
  });
}

std::vector<Positions> unilateral_normal_filter_bank(const Positions& normals, const MeshTopology& topo,
                                                     std::span<const double> thresholds, int iterations,
                                                     const Progress& progress, std::string_view stage) {
  if (iterations < 1) return std::vector<Positions>(thresholds.size(), normals);
  // The first sweep writes every row: the outputs start uninitialised, not as copies of the input.
  std::vector<Positions> out;
  out.reserve(thresholds.size());
  for (std::size_t t = 0; t < thresholds.size(); ++t) out.emplace_back(normals.rows(), 3);
  // The first sweep, in groups of up to eight thresholds: one gather and one dot product per
  // neighbour serve the whole group, and each sum adds the same terms in the same order as
  // unilateral_sum (a zero weight included), so the results are the separate filters' own.
  constexpr std::size_t kGroup = 8;
  for (std::size_t first = 0; first < thresholds.size(); first += kGroup) {
    const std::size_t count = std::min(kGroup, thresholds.size() - first);
    parallel_for(static_cast<std::size_t>(normals.rows()), [&](std::size_t i) {
      const Vec3 ni = normals.row(static_cast<Eigen::Index>(i));
      std::array<Vec3, kGroup> sum;
      const double self = ni.dot(ni);
      for (std::size_t t = 0; t < count; ++t) sum[t] = unilateral_weight(self, thresholds[first + t]) * ni;
      for (const auto j : topo.face_faces.row(i)) {
        const Vec3 nj = normals.row(j);
        const double cosine = ni.dot(nj);
        for (std::size_t t = 0; t < count; ++t) sum[t] += unilateral_weight(cosine, thresholds[first + t]) * nj;
      }
      for (std::size_t t = 0; t < count; ++t) {
        const double len = sum[t].norm();
        out[first + t].row(static_cast<Eigen::Index>(i)) = len > 0.0 ? Vec3(sum[t] / len) : ni;
      }
    });
  }
  const double sweeps = static_cast<double>(iterations);
  progress.report(stage, 1.0 / sweeps);
  Positions scratch;
  for (std::size_t t = 0; t < thresholds.size(); ++t) {
    const double done = static_cast<double>(t) / static_cast<double>(thresholds.size());
    const double share = 1.0 / static_cast<double>(thresholds.size());
    out[t] = iterate_face_normals(
        std::move(out[t]), iterations - 1,
        sub_progress(progress, (1.0 + (sweeps - 1.0) * done) / sweeps,
                     (1.0 + (sweeps - 1.0) * (done + share)) / sweeps),
        stage, [&](std::size_t i, const Positions& n) { return unilateral_sum(i, n, topo, thresholds[t]); }, scratch);
  }
  return out;
}

VertexUpdateReport unilateral_denoising(Mesh& mesh, const MeshTopology& topo, const UnilateralDenoisingParams& params,
                                        const Progress& progress, std::string_view stage) {
  return denoise_in_two_stages(
      mesh, topo, params.normal.iterations, params.vertex, progress, stage, [&](const Progress& normal_progress) {
        return unilateral_normal_filter(face_normals(mesh), topo, params.normal, normal_progress, stage);
      });
}

}  // namespace medmesh::filters
