#include "medmesh/staircase/normal_tensor_voting.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::staircase {

const char* to_string(VertexClass c) noexcept {
  switch (c) {
    case VertexClass::Face: return "face";
    case VertexClass::Edge: return "edge";
    case VertexClass::Corner: return "corner";
  }
  return "unknown";
}

namespace {

Vec3 eigenvalue_triple(const Mesh& mesh, const MeshTopology& topo, const Positions& normals, const Positions& centroids,
                       const Eigen::VectorXd& areas, std::size_t v) {
  const auto ring = topo.vertex_faces.row(v);
  const Vec3 x = mesh.vertices.row(static_cast<Eigen::Index>(v));
  double a_max = 0.0, sigma = 0.0;
  for (const auto f : ring) {
    a_max = std::max(a_max, areas(f));
    sigma = std::max(sigma, (centroids.row(f).transpose() - x).norm());
  }
  if (a_max <= 0.0 || sigma <= 0.0) return Vec3(1.0, 0.0, 0.0);  // collapsed ring: no feature evidence
  Eigen::Matrix3d t = Eigen::Matrix3d::Zero();
  for (const auto f : ring) {
    const Vec3 n = normals.row(f);
    const double mu = areas(f) / a_max * std::exp(-3.0 * (centroids.row(f).transpose() - x).norm() / sigma);
    t += mu * n * n.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(t, Eigen::EigenvaluesOnly);  // closed form for 3×3
  // Ascending from Eigen; clamp round-off below zero of the PSD tensor.
  const Vec3 ascending = solver.eigenvalues().cwiseMax(0.0);
  const Vec3 lambda(ascending(2), ascending(1), ascending(0));
  const double norm = lambda.norm();
  return norm > 0.0 ? Vec3(lambda / norm) : Vec3(1.0, 0.0, 0.0);
}

}  // namespace

TensorVoting normal_tensor_voting(const Mesh& mesh, const MeshTopology& topo, const Positions& normals,
                                  const TensorVotingParams& params) {
  if (normals.rows() != mesh.faces.rows())
    throw Error(ErrorKind::InvalidArgument, "tensor voting needs one normal per face");
  if (params.kmeans_iterations < 1) throw Error(ErrorKind::InvalidArgument, "k-means needs at least one iteration");
  const std::size_t n = mesh.num_vertices();
  const Positions centroids = face_centroids(mesh);
  const Eigen::VectorXd areas = face_areas(mesh);

  TensorVoting out;
  out.eigenvalues.resize(static_cast<Eigen::Index>(n), 3);
  parallel_for(n, [&](std::size_t v) {
    out.eigenvalues.row(static_cast<Eigen::Index>(v)) =
        eigenvalue_triple(mesh, topo, normals, centroids, areas, v).transpose();
  });

  out.centroids = {Vec3(1, 0, 0), Vec3(1, 1, 0).normalized(), Vec3(1, 1, 1).normalized()};
  std::vector<std::uint8_t> label(n, 0);
  for (int it = 0; it < params.kmeans_iterations; ++it) {
    std::vector<std::uint8_t> changed(n, 0);
    parallel_for(n, [&](std::size_t v) {
      const Vec3 e = out.eigenvalues.row(static_cast<Eigen::Index>(v));
      std::uint8_t best = 0;
      double best_d = (e - out.centroids[0]).squaredNorm();
      for (std::uint8_t c = 1; c < 3; ++c) {
        const double d = (e - out.centroids[c]).squaredNorm();
        if (d < best_d) best_d = d, best = c;
      }
      changed[v] = best != label[v] || it == 0;
      label[v] = best;
    });
    std::array<Vec3, 3> sum{Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
    std::array<std::size_t, 3> count{0, 0, 0};
    for (std::size_t v = 0; v < n; ++v) {
      sum[label[v]] += out.eigenvalues.row(static_cast<Eigen::Index>(v)).transpose();
      ++count[label[v]];
    }
    for (int c = 0; c < 3; ++c)
      if (count[c] > 0) out.centroids[c] = sum[c] / static_cast<double>(count[c]);
    if (std::find(changed.begin(), changed.end(), 1) == changed.end()) break;
  }
  out.classes.resize(n);
  for (std::size_t v = 0; v < n; ++v) out.classes[v] = static_cast<VertexClass>(label[v]);
  return out;
}

}  // namespace medmesh::staircase
