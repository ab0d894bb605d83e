#include "medmesh/staircase/slice_crease_detection.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <tbb/enumerable_thread_specific.h>
#include <Eigen/Eigenvalues>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::staircase {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Per-thread visit marks over the whole mesh: one pass per vertex without sorting or clearing.
struct Scratch {
  std::vector<std::uint32_t> vertex_mark, face_mark;
  std::uint32_t tick = 0;
  std::vector<std::int32_t> reached, faces;
  std::vector<double> distance;  // of each face centroid from v
};

// Faces incident to the vertices within `hops` edges of v (breadth first; `reached` in BFS order).
void neighbourhood_faces(const MeshTopology& topo, std::size_t v, int hops, Scratch& s) {
  ++s.tick;
  s.reached.assign(1, static_cast<std::int32_t>(v));
  s.vertex_mark[v] = s.tick;
  std::size_t begin = 0;
  for (int h = 0; h < hops; ++h) {
    const std::size_t end = s.reached.size();
    for (std::size_t i = begin; i < end; ++i)
      for (const auto w : topo.vertex_vertices.row(static_cast<std::size_t>(s.reached[i])))
        if (s.vertex_mark[static_cast<std::size_t>(w)] != s.tick) {
          s.vertex_mark[static_cast<std::size_t>(w)] = s.tick;
          s.reached.push_back(w);
        }
    begin = end;
  }
  s.faces.clear();
  for (const auto u : s.reached)
    for (const auto f : topo.vertex_faces.row(static_cast<std::size_t>(u)))
      if (s.face_mark[static_cast<std::size_t>(f)] != s.tick) {
        s.face_mark[static_cast<std::size_t>(f)] = s.tick;
        s.faces.push_back(f);
      }
}

// An upper bound on the angle between unit vectors a and b from their chord c: 2·asin(c/2) ≤
// c/√(1 − c²/4), a square root where the angle itself would take an acos.
double angle_bound(const Vec3& a, const Vec3& b) {
  const double c2 = (a - b).squaredNorm();
  return c2 >= 4.0 ? kPi : std::sqrt(c2 / (1.0 - 0.25 * c2));
}

// Per vertex, a cone (axis, half-angle bound) holding the normals of every face incident to the
// vertices within `hops` edges: the cone of each vertex's own faces, then `hops` times the union with
// its neighbours' cones (each widened by the angle between the axes). Zero normals are left out:
// they add nothing to the tensor.
struct NormalCones {
  Positions axis;
  Eigen::VectorXd angle;
};

NormalCones hop_normal_cones(const MeshTopology& topo, const Positions& normals, int hops, std::size_t n) {
  NormalCones cones{Positions(static_cast<Eigen::Index>(n), 3), Eigen::VectorXd(static_cast<Eigen::Index>(n))};
  parallel_for(n, [&](std::size_t v) {
    const auto i = static_cast<Eigen::Index>(v);
    Vec3 sum = Vec3::Zero();
    for (const auto f : topo.vertex_faces.row(v)) sum += Vec3(normals.row(f));
    const double len = sum.norm();
    const Vec3 axis = len > 0.0 ? Vec3(sum / len) : Vec3::UnitZ();
    double angle = 0.0;
    for (const auto f : topo.vertex_faces.row(v))
      if (!normals.row(f).isZero()) angle = std::max(angle, angle_bound(axis, Vec3(normals.row(f))));
    cones.axis.row(i) = axis.transpose();
    cones.angle(i) = angle;
  });
  Eigen::VectorXd widened(static_cast<Eigen::Index>(n));
  for (int h = 0; h < hops; ++h) {
    parallel_for(n, [&](std::size_t v) {
      const auto i = static_cast<Eigen::Index>(v);
      const Vec3 axis = cones.axis.row(i);
      double angle = cones.angle(i);
      for (const auto w : topo.vertex_vertices.row(v))
        angle = std::max(angle, angle_bound(axis, Vec3(cones.axis.row(w))) + cones.angle(w));
      widened(i) = std::min(angle, kPi);
    });
    cones.angle.swap(widened);
  }
  return cones;
}

}  // namespace

std::vector<std::uint8_t> detect_slice_creases(const Mesh& mesh, const MeshTopology& topo, const Positions& normals,
                                               const Vec3& direction, std::span<const std::uint8_t> skip,
                                               const SliceCreaseParams& params) {
  if (normals.rows() != mesh.faces.rows())
    throw Error(ErrorKind::InvalidArgument, "crease detection needs one normal per face");
  if (!(std::abs(direction.norm() - 1.0) < 1e-6))
    throw Error(ErrorKind::InvalidArgument, "slice direction must be a unit vector");
  if (params.hops < 0 || !(params.min_dihedral_deg > 0.0 && params.min_dihedral_deg < 180.0) ||
      !(params.max_axis_angle_deg >= 0.0 && params.max_axis_angle_deg <= 90.0))
    throw Error(ErrorKind::InvalidArgument,
                "crease detection needs hops >= 0, a dihedral in (0, 180) and an axis angle in [0, 90] degrees");
  const std::size_t n = mesh.num_vertices();
  if (!skip.empty() && skip.size() != n)
    throw Error(ErrorKind::InvalidArgument, "crease detection: skip flags need one entry per vertex");
  std::vector<std::uint8_t> crease(n, 0);
  if (!params.enabled) return crease;
  const double half = 0.5 * params.min_dihedral_deg * kPi / 180.0;
  const double min_ratio = std::tan(half) * std::tan(half);
  const double min_alignment = std::cos(params.max_axis_angle_deg * kPi / 180.0);
  const Positions centroids = face_centroids(mesh);
  const Eigen::VectorXd areas = face_areas(mesh);
  // Normals within θ of one axis bound λ2/λ1 by tan²θ (λ1 ≥ W cos²θ, λ2 ≤ W sin²θ for the weight
  // sum W): where that bound is under the ratio with a 10 % margin for round-off, the vertex is no
  // crease and its neighbourhood is never walked (most of a smooth surface).
  const NormalCones cones = hop_normal_cones(topo, normals, params.hops, n);
  const double max_spread = std::atan(std::sqrt(0.9 * min_ratio));
  tbb::enumerable_thread_specific<Scratch> scratch;
  parallel_for(n, [&](std::size_t v) {
    if (!skip.empty() && skip[v]) return;
    if (cones.angle(static_cast<Eigen::Index>(v)) < max_spread) return;
    Scratch& s = scratch.local();
    if (s.vertex_mark.empty()) s.vertex_mark.assign(n, 0), s.face_mark.assign(mesh.num_faces(), 0);
    neighbourhood_faces(topo, v, params.hops, s);
    const Vec3 x = mesh.vertices.row(static_cast<Eigen::Index>(v));
    s.distance.resize(s.faces.size());
    double sigma = 0.0;
    for (std::size_t i = 0; i < s.faces.size(); ++i) {
      s.distance[i] = (centroids.row(s.faces[i]).transpose() - x).norm();
      sigma = std::max(sigma, s.distance[i]);
    }
    if (!(sigma > 0.0)) return;
    // A_max of μ_i only scales the tensor, and the tests below are scale-free.
    Eigen::Matrix3d t = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < s.faces.size(); ++i) {
      const Vec3 nf = normals.row(s.faces[i]);
      t.noalias() += areas(s.faces[i]) * std::exp(-3.0 * s.distance[i] / sigma) * nf * nf.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    solver.computeDirect(t);                   // closed form for 3×3: the crease test needs no more precision
    const Vec3 lambda = solver.eigenvalues();  // ascending
    if (!(lambda(2) > 0.0)) return;
    crease[v] =
        lambda(1) >= min_ratio * lambda(2) && std::abs(solver.eigenvectors().col(0).dot(direction)) >= min_alignment;
  });
  return crease;
}

}  // namespace medmesh::staircase
