#include "medmesh/filters/bilateral_normal_filter.hpp"

#include <cmath>

#include <tbb/parallel_reduce.h>

#include "medmesh/filters/face_normal_iteration.hpp"

namespace medmesh::filters {

double mean_adjacent_centroid_distance(const Positions& centroids, const MeshTopology& topo) {
  const Csr& ef = topo.face_edge_faces;
  using Acc = std::pair<double, std::size_t>;
  const Acc acc = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, ef.rows(), 4096), Acc{0.0, 0},
      [&](const tbb::blocked_range<std::size_t>& r, Acc a) {
        for (std::size_t f = r.begin(); f != r.end(); ++f)
          for (const auto g : ef.row(f)) {
            a.first += (centroids.row(f) - centroids.row(g)).norm();
            ++a.second;
          }
        return a;
      },
      [](Acc a, const Acc& b) {
        return Acc{a.first + b.first, a.second + b.second};
      });
  return acc.second > 0 ? acc.first / static_cast<double>(acc.second) : 0.0;
}

Positions bilateral_normal_filter(const Positions& normals, const Positions& centroids, const Eigen::VectorXd& areas,
                                  const MeshTopology& topo, const BilateralNormalParams& params,
                                  const Progress& progress, std::string_view stage) {
  const double sigma_c = params.sigma_c_multiplier * mean_adjacent_centroid_distance(centroids, topo);
  // A mesh without edge-adjacent faces has no spatial scale; its normals have no neighbours anyway.
  const double inv_2sc2 = sigma_c > 0.0 ? 1.0 / (2.0 * sigma_c * sigma_c) : 0.0;
  const double inv_2ss2 = 1.0 / (2.0 * params.sigma_s * params.sigma_s);
  return iterate_face_normals(normals, params.iterations, progress, stage, [&](std::size_t i, const Positions& n) {
    const Vec3 ni = n.row(i);
    const Vec3 ci = centroids.row(i);
    Vec3 sum = Vec3::Zero();
    for (const auto j : topo.face_faces.row(i)) {
      const Vec3 nj = n.row(j);
      const double dc2 = (ci - Vec3(centroids.row(j))).squaredNorm();
      const double dn2 = (ni - nj).squaredNorm();
      sum += areas(j) * std::exp(-dc2 * inv_2sc2 - dn2 * inv_2ss2) * nj;
    }
    return sum;
  });
}

VertexUpdateReport bilateral_denoising(Mesh& mesh, const MeshTopology& topo, const BilateralDenoisingParams& params,
                                       const Progress& progress, std::string_view stage) {
  return denoise_in_two_stages(
      mesh, topo, params.normal.iterations, params.vertex, progress, stage, [&](const Progress& normal_progress) {
        return bilateral_normal_filter(face_normals(mesh), face_centroids(mesh), face_areas(mesh), topo, params.normal,
                                       normal_progress, stage);
      });
}

}  // namespace medmesh::filters
