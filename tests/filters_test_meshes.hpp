#pragma once
// Meshes with known answers for the filters tests: a voxelised (staircase) sphere, a subdivided
// cube, and error measures against the analytic surfaces.
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include "medmesh/mesh.hpp"

namespace medmesh::test {

// Mean angle (degrees) between each face normal and the sphere's radial direction at the face
// centroid: the analytic normal of a sphere centred at `centre`.
inline double sphere_normal_error_deg(const Mesh& mesh, const Vec3& centre = Vec3::Zero()) {
  const Positions n = face_normals(mesh), c = face_centroids(mesh);
  double sum = 0.0;
  for (Eigen::Index f = 0; f < n.rows(); ++f) {
    const Vec3 radial = (Vec3(c.row(f)) - centre).normalized();
    sum += std::acos(std::clamp(radial.dot(Vec3(n.row(f))), -1.0, 1.0));
  }
  return sum / static_cast<double>(n.rows()) * 180.0 / M_PI;
}

// Mean |‖x_v − centre‖ − radius| over the vertices.
inline double sphere_radial_error(const Mesh& mesh, double radius, const Vec3& centre = Vec3::Zero()) {
  double sum = 0.0;
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
    sum += std::abs((Vec3(mesh.vertices.row(v)) - centre).norm() - radius);
  return sum / static_cast<double>(mesh.vertices.rows());
}

// Boundary of the voxels whose centres lie inside a sphere of `radius` voxels, as the quad soup of
// exposed voxel faces split into triangles with merged lattice vertices: the staircase surface of
// a binary mask, centred at the origin, with voxel size `spacing` (mm; thick slices along z).
inline Mesh voxel_sphere(double radius, const Vec3& spacing = Vec3::Ones()) {
  const int r = static_cast<int>(std::ceil(radius / spacing.minCoeff())) + 1;
  const auto inside = [&](int i, int j, int k) {
    return Vec3(i, j, k).cwiseProduct(spacing).squaredNorm() <= radius * radius;
  };
  std::map<std::array<int, 3>, int> index;
  std::vector<Vec3> points;
  std::vector<std::array<int, 3>> tris;
  const auto vertex = [&](int i, int j, int k) {
    const auto [it, fresh] = index.try_emplace({i, j, k}, static_cast<int>(points.size()));
    if (fresh) points.push_back(Vec3(i - 0.5, j - 0.5, k - 0.5).cwiseProduct(spacing));
    return it->second;
  };
  // Each direction: the neighbour offset and the exposed face's corners (lattice offsets from the
  // voxel's lower corner), counter-clockwise seen from outside.
  struct Side {
    std::array<int, 3> d;
    std::array<std::array<int, 3>, 4> q;
  };
  const std::array<Side, 6> sides = {{
      {{1, 0, 0}, {{{1, 0, 0}, {1, 1, 0}, {1, 1, 1}, {1, 0, 1}}}},
      {{-1, 0, 0}, {{{0, 0, 0}, {0, 0, 1}, {0, 1, 1}, {0, 1, 0}}}},
      {{0, 1, 0}, {{{0, 1, 0}, {0, 1, 1}, {1, 1, 1}, {1, 1, 0}}}},
      {{0, -1, 0}, {{{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}}}},
      {{0, 0, 1}, {{{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}}}},
      {{0, 0, -1}, {{{0, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}}}},
  }};
  for (int i = -r; i <= r; ++i)
    for (int j = -r; j <= r; ++j)
      for (int k = -r; k <= r; ++k) {
        if (!inside(i, j, k)) continue;
        for (const auto& s : sides) {
          if (inside(i + s.d[0], j + s.d[1], k + s.d[2])) continue;
          std::array<int, 4> c;
          for (int m = 0; m < 4; ++m) c[m] = vertex(i + s.q[m][0], j + s.q[m][1], k + s.q[m][2]);
          tris.push_back({c[0], c[1], c[2]});
          tris.push_back({c[0], c[2], c[3]});
        }
      }
  Mesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (std::size_t v = 0; v < points.size(); ++v) mesh.vertices.row(v) = points[v];
  mesh.faces.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t f = 0; f < tris.size(); ++f) mesh.faces.row(f) << tris[f][0], tris[f][1], tris[f][2];
  return mesh;
}

// Cube [-1, 1]³ with each side an n × n grid of split squares (shared vertices along the edges).
inline Mesh subdivided_cube(int n) {
  std::map<std::array<int, 3>, int> index;
  Mesh mesh;
  std::vector<Vec3> points;
  std::vector<std::array<int, 3>> tris;
  const auto vertex = [&](const std::array<int, 3>& g) {
    const auto [it, fresh] = index.try_emplace(g, static_cast<int>(points.size()));
    if (fresh) points.push_back(Vec3(g[0], g[1], g[2]) * (2.0 / n) - Vec3::Ones());
    return it->second;
  };
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int u = (axis + 1) % 3, w = (axis + 2) % 3;  // (u, w, axis) is right-handed
      for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) {
          std::array<std::array<int, 3>, 4> q;
          const int ca[4] = {a, a + 1, a + 1, a}, cb[4] = {b, b, b + 1, b + 1};
          for (int m = 0; m < 4; ++m) {
            q[m][axis] = side * n;
            q[m][u] = ca[m];
            q[m][w] = cb[m];
          }
          int c[4];
          for (int m = 0; m < 4; ++m) c[m] = vertex(q[m]);
          if (side == 1) {
            tris.push_back({c[0], c[1], c[2]});
            tris.push_back({c[0], c[2], c[3]});
          } else {
            tris.push_back({c[0], c[2], c[1]});
            tris.push_back({c[0], c[3], c[2]});
          }
        }
    }
  mesh.vertices.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (std::size_t v = 0; v < points.size(); ++v) mesh.vertices.row(v) = points[v];
  mesh.faces.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t f = 0; f < tris.size(); ++f) mesh.faces.row(f) << tris[f][0], tris[f][1], tris[f][2];
  return mesh;
}

// Unit normals rotated by Gaussian noise of `sigma` (radians, roughly) per component; seeded.
inline Positions perturbed_normals(const Positions& normals, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  Positions out = normals;
  for (Eigen::Index f = 0; f < out.rows(); ++f) {
    const Vec3 n = Vec3(out.row(f)) + Vec3(noise(rng), noise(rng), noise(rng));
    out.row(f) = n.normalized();
  }
  return out;
}

}  // namespace medmesh::test
