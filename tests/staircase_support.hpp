#pragma once
// Shared by the staircase quality tests: small phantom pairs at 1 mm, the phantom-defined ground
// truth of staircase and ridge vertices, and rigid rotations of a mesh with its slice axis.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "medmesh/mesh.hpp"
#include "medmesh/synth/phantoms.hpp"
#include "medmesh/synth/synth_pair.hpp"

namespace medmesh::test {

inline constexpr double kPi = 3.14159265358979323846;

inline double angle_deg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / kPi;
}
// Angle between two axes (sign-free), degrees.
inline double axis_angle_deg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(std::abs(a.normalized().dot(b.normalized())), 0.0, 1.0)) * 180.0 / kPi;
}

// Fast pairs: 1 mm HR mask, reference grid at half that, slices along z.
inline synth::SynthPair small_pair(const synth::Phantom& phantom, int k, double hr_spacing = 1.0) {
  synth::PairParams p;
  p.k = k;
  p.axis = 2;
  p.hr_spacing = hr_spacing;
  p.ref_spacing = 0.5 * hr_spacing;
  return synth::make_phantom_pair(phantom, p);
}

inline Mesh rotated(const Mesh& mesh, const Eigen::Matrix3d& r) {
  Mesh out = mesh;
  out.vertices = (mesh.vertices * r.transpose()).eval();
  if (mesh.slice_direction) out.slice_direction = r * *mesh.slice_direction;
  return out;
}

// Ground truth staircase vertices of a coarse MC mesh, from the phantom and the slice geometry.
// With the binary mask sampled on slices c·s along the axis d, MC at level 0.5 puts the vertices of
// every edge along d exactly half-way, on the transition planes (c + ½)·s: that is where the
// treads ("terraces") of the stairs lie, and no other vertex does. A terrace face has its three
// corners on one transition plane. A vertex is a staircase vertex when it lies on a transition
// plane at the rim of a terrace (incident to a terrace face and a non-terrace face) and one of its
// incident facets is more than 30° off the phantom's true normal there (the step is an artefact,
// not the shape).
inline std::vector<std::uint8_t> staircase_truth(const synth::SynthPair& pair, const synth::Phantom& phantom,
                                                 double max_deviation_deg = 30.0) {
  const Mesh& mesh = pair.coarse;
  const int axis = pair.coarse_mask.slice_axis();
  const Vec3 d = pair.coarse_mask.voxel_to_world.block<3, 1>(0, axis).normalized();
  const double s = pair.coarse_mask.voxel_to_world.block<3, 1>(0, axis).norm();
  const Vec3 origin = pair.coarse_mask.voxel_to_world.block<3, 1>(0, 3);
  const std::size_t n = mesh.num_vertices();
  std::vector<std::uint8_t> on_plane(n);
  std::vector<double> level(n);
  for (std::size_t v = 0; v < n; ++v) {
    const double t = (mesh.vertices.row(v).transpose() - origin).dot(d) / s;
    level[v] = std::floor(t);
    on_plane[v] = std::abs(t - std::floor(t) - 0.5) < 1e-4;
  }
  const MeshTopology topo = MeshTopology::build(mesh);
  const Positions normals = face_normals(mesh);
  const Positions centroids = face_centroids(mesh);
  std::vector<std::uint8_t> truth(n, 0);
  for (std::size_t v = 0; v < n; ++v) {
    if (!on_plane[v]) continue;
    bool terrace = false, other = false;
    double deviation = 0.0;
    for (const auto f : topo.vertex_faces.row(v)) {
      bool flat = true;
      for (int k = 0; k < 3; ++k) {
        const auto u = mesh.faces(f, k);
        flat = flat && on_plane[u] && level[u] == level[v];
      }
      (flat ? terrace : other) = true;
      const Vec3 g = synth::phantom_gradient(phantom, centroids.row(f).transpose());
      if (normals.row(f).squaredNorm() > 0.0) deviation = std::max(deviation, angle_deg(normals.row(f), g));
    }
    truth[v] = terrace && other && deviation > max_deviation_deg;
  }
  return truth;
}

// Vertices within about `radius` mm of a crease of the phantom: the true normals of surface points
// around the vertex spread by more than `crease_deg`. Only creases whose normals are all within
// `max_tilt_deg` of perpendicular to `axis` count (real ridges running across the slices).
inline std::vector<std::uint8_t> ridge_truth(const Mesh& mesh, const synth::Phantom& phantom, const Vec3& axis,
                                             double radius = 1.0, double crease_deg = 40.0,
                                             double max_tilt_deg = 30.0) {
  std::vector<std::uint8_t> ridge(mesh.num_vertices(), 0);
  const double max_dot = std::sin(max_tilt_deg * kPi / 180.0);
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    const Vec3 p = mesh.vertices.row(v);
    std::vector<Vec3> gs;
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j)
        for (int k = -1; k <= 1; ++k) {
          Vec3 q = p + ((i || j || k) ? Vec3(Vec3(i, j, k).normalized() * radius) : Vec3::Zero());
          for (int it = 0; it < 3; ++it) {  // onto the zero set
            const Vec3 g = synth::phantom_gradient(phantom, q);
            q -= phantom.eval(q) * g / std::max(1e-12, g.squaredNorm());
          }
          gs.push_back(synth::phantom_gradient(phantom, q).normalized());
        }
    double spread = 0.0;
    bool across = true;
    for (std::size_t a = 0; a < gs.size(); ++a) {
      across = across && std::abs(gs[a].dot(axis)) < max_dot;
      for (std::size_t b = a + 1; b < gs.size(); ++b) spread = std::max(spread, angle_deg(gs[a], gs[b]));
    }
    ridge[v] = across && spread > crease_deg;
  }
  return ridge;
}

}  // namespace medmesh::test
