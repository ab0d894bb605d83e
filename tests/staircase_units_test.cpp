// Unit checks of the staircase module on meshes with known answers (issue 3): tensor voting on a
// cube, the slice estimate on a terraced box and a sphere, decoupling, creases across the slices on a
// folded grid, λ_v and the Laplacian guards.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "medmesh/error.hpp"
#include "medmesh/staircase/detect_staircases.hpp"
#include "medmesh/staircase/labelled_ply.hpp"
#include "medmesh/staircase/slice_crease_detection.hpp"
#include "medmesh/staircase/staircase_laplacian.hpp"
#include "test_support.hpp"

namespace medmesh {
namespace {

using namespace staircase;

// Closed box [0,a]x[0,b]x[0,c] with each face split into an n x n grid of quads (2 triangles each).
Mesh grid_box(const Vec3& size, int n) {
  Mesh mesh;
  std::vector<Vec3> points;
  std::vector<Eigen::Vector3i> tris;
  auto index_of = [&](const Vec3& p) {
    for (std::size_t i = 0; i < points.size(); ++i)
      if ((points[i] - p).norm() < 1e-9) return static_cast<int>(i);
    points.push_back(p);
    return static_cast<int>(points.size() - 1);
  };
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          auto corner = [&](int di, int dj) {
            Vec3 p;
            p[axis] = side * size[axis];
            p[u] = size[u] * (i + di) / n;
            p[v] = size[v] * (j + dj) / n;
            return index_of(p);
          };
          const int a = corner(0, 0), b = corner(1, 0), c = corner(1, 1), d = corner(0, 1);
          if (side == 1)
            tris.push_back({a, b, c}), tris.push_back({a, c, d});
          else
            tris.push_back({a, c, b}), tris.push_back({a, d, c});
        }
    }
  mesh.vertices.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (std::size_t i = 0; i < points.size(); ++i) mesh.vertices.row(static_cast<Eigen::Index>(i)) = points[i];
  mesh.faces.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t i = 0; i < tris.size(); ++i) mesh.faces.row(static_cast<Eigen::Index>(i)) = tris[i].transpose();
  return mesh;
}

bool on_edge(const Vec3& p, const Vec3& size) {
  int extreme = 0;
  for (int k = 0; k < 3; ++k) extreme += std::abs(p[k]) < 1e-9 || std::abs(p[k] - size[k]) < 1e-9;
  return extreme >= 2;
}

TEST(StaircaseUnits, TensorVotingFindsCubeEdgesAndCorners) {
  const Vec3 size(10, 10, 10);
  const Mesh box = grid_box(size, 6);
  const MeshTopology topo = MeshTopology::build(box);
  const auto voting = normal_tensor_voting(box, topo, face_normals(box));
  for (std::size_t v = 0; v < box.num_vertices(); ++v) {
    const Vec3 p = box.vertices.row(static_cast<Eigen::Index>(v));
    int extreme = 0;
    for (int k = 0; k < 3; ++k) extreme += std::abs(p[k]) < 1e-9 || std::abs(p[k] - size[k]) < 1e-9;
    const VertexClass expected = extreme == 3   ? VertexClass::Corner
                                 : extreme == 2 ? VertexClass::Edge
                                                : VertexClass::Face;
    EXPECT_EQ(voting.classes[v], expected) << p.transpose();
    EXPECT_NEAR(voting.eigenvalues.row(static_cast<Eigen::Index>(v)).norm(), 1.0, 1e-12);
  }
}

TEST(StaircaseUnits, SmoothSphereHasNoFeaturesAndNoConfidence) {
  const Mesh sphere = test::icosphere(15.0, 4);
  const MeshTopology topo = MeshTopology::build(sphere);
  const auto voting = normal_tensor_voting(sphere, topo, face_normals(sphere));
  EXPECT_EQ(std::count(voting.classes.begin(), voting.classes.end(), VertexClass::Face),
            static_cast<std::ptrdiff_t>(sphere.num_vertices()));
  const auto estimate = estimate_slice_direction(face_normals(sphere), feature_faces(topo, voting.classes));
  EXPECT_EQ(estimate.feature_faces, 0u);
  EXPECT_EQ(estimate.confidence, 0.0);
}

TEST(StaircaseUnits, CubeEdgesAcrossTheAxisAreStaircasesAlongItRealFeatures) {
  // With slice axis z, the top and bottom rims of a cube have facets perpendicular to z (treads):
  // staircases. The vertical edges have none: real features. The estimate cannot tell x, y, z apart.
  const Vec3 size(10, 10, 10);
  const Mesh box = grid_box(size, 6);
  const MeshTopology topo = MeshTopology::build(box);
  const Positions normals = face_normals(box);
  const auto voting = normal_tensor_voting(box, topo, normals);
  const auto stairs = decouple_staircases(topo, normals, voting.classes, Vec3::UnitZ());
  for (std::size_t v = 0; v < box.num_vertices(); ++v) {
    const Vec3 p = box.vertices.row(static_cast<Eigen::Index>(v));
    const bool rim = on_edge(p, size) && (std::abs(p.z()) < 1e-9 || std::abs(p.z() - size.z()) < 1e-9);
    EXPECT_EQ(stairs[v] != 0, rim) << p.transpose();
  }
  const auto estimate = estimate_slice_direction(normals, feature_faces(topo, voting.classes));
  EXPECT_LT(estimate.confidence, 0.25);
  EXPECT_NEAR(estimate.direction.cwiseAbs().maxCoeff(), 1.0, 1e-9);  // one of the axes
  EXPECT_THROW(decouple_staircases(topo, normals, voting.classes, Vec3(0, 0, 2)), Error);
}

// A 20 x 20 grid folded by 70 deg about the line x = 10 (axis y): the fold is a crease along y. With
// y as the slice axis it is a real crease; with x or z (the fold then lies in a slice plane, where
// stair steps do) it is not; a flat grid has none, and skipped vertices stay 0.
TEST(StaircaseUnits, SliceCreasesNeedAnEdgeAlongTheSliceAxis) {
  Mesh folded = test::grid_mesh(20);
  const Mesh flat = folded;
  const double angle = 70.0 * 3.14159265358979323846 / 180.0;
  for (Eigen::Index v = 0; v < folded.vertices.rows(); ++v) {
    const double x = folded.vertices(v, 0) - 10.0;
    if (x > 0) folded.vertices.row(v) = Vec3(10.0 + x * std::cos(angle), folded.vertices(v, 1), x * std::sin(angle));
  }
  const MeshTopology topo = MeshTopology::build(folded);
  const Positions normals = face_normals(folded);
  std::vector<std::uint8_t> near_fold(folded.num_vertices());
  for (std::size_t v = 0; v < near_fold.size(); ++v)
    near_fold[v] = std::abs(flat.vertices(static_cast<Eigen::Index>(v), 0) - 10.0) < 1.5 &&
                   flat.vertices(static_cast<Eigen::Index>(v), 1) > 3 &&
                   flat.vertices(static_cast<Eigen::Index>(v), 1) < 17;
  const auto along = detect_slice_creases(folded, topo, normals, Vec3::UnitY());
  std::size_t found = 0, elsewhere = 0;
  for (std::size_t v = 0; v < along.size(); ++v) {
    found += along[v] && near_fold[v];
    elsewhere += along[v] && std::abs(flat.vertices(static_cast<Eigen::Index>(v), 0) - 10.0) > 3.5;
  }
  EXPECT_EQ(found, static_cast<std::size_t>(std::count(near_fold.begin(), near_fold.end(), 1)));
  EXPECT_EQ(elsewhere, 0u);
  for (const Vec3& d : {Vec3(Vec3::UnitX()), Vec3(Vec3::UnitZ())}) {
    const auto across = detect_slice_creases(folded, topo, normals, d);
    EXPECT_EQ(std::count(across.begin(), across.end(), 1), 0);
  }
  const auto none = detect_slice_creases(flat, MeshTopology::build(flat), face_normals(flat), Vec3::UnitY());
  EXPECT_EQ(std::count(none.begin(), none.end(), 1), 0);
  const auto skipped = detect_slice_creases(folded, topo, normals, Vec3::UnitY(), near_fold);
  for (std::size_t v = 0; v < skipped.size(); ++v) EXPECT_FALSE(skipped[v] && near_fold[v]);
  EXPECT_THROW(detect_slice_creases(folded, topo, normals, Vec3(0, 2, 0)), Error);
  EXPECT_THROW(detect_slice_creases(folded, topo, normals, Vec3::UnitY(), std::vector<std::uint8_t>(3)), Error);
}

TEST(StaircaseUnits, StepWeightsFollowEquation7) {
  Positions points(4, 3);
  points << 0, 0, 0, 1, 0, 0, 2, 0, 0, 4, 0, 0;
  const std::vector<std::uint8_t> stairs{1, 0, 0, 0};
  double d_max = 0.0;
  const auto global = staircase_step_weights(points, stairs, {}, &d_max);
  EXPECT_DOUBLE_EQ(d_max, 4.0);
  EXPECT_DOUBLE_EQ(global[0], 1.0);
  EXPECT_DOUBLE_EQ(global[1], 0.75);
  EXPECT_DOUBLE_EQ(global[3], 0.0);
  StaircaseLaplacianParams local;
  local.falloff = StaircaseFalloff::Local;
  local.local_radius_mm = 2.0;
  local.local_floor = 0.2;
  const auto moench = staircase_step_weights(points, stairs, local);
  EXPECT_DOUBLE_EQ(moench[1], 0.6);
  EXPECT_DOUBLE_EQ(moench[3], 0.2);
  const auto none = staircase_step_weights(points, std::vector<std::uint8_t>(4, 0), {});
  EXPECT_TRUE(std::all_of(none.begin(), none.end(), [](double l) { return l == 0.0; }));
  EXPECT_THROW(staircase_step_weights(points, std::vector<std::uint8_t>(3, 0), {}), Error);
}

TEST(StaircaseUnits, LaplacianMovesOnlyNearStaircasesAndKeepsBoundaryFixed) {
  Mesh sphere = test::icosphere(10.0, 3);
  // Open it: drop the faces around the top so there is a boundary.
  std::vector<Eigen::Index> keep;
  for (Eigen::Index f = 0; f < sphere.faces.rows(); ++f) {
    double z = 0;
    for (int k = 0; k < 3; ++k) z += sphere.vertices(sphere.faces(f, k), 2);
    if (z / 3 < 9.0) keep.push_back(f);
  }
  Triangles faces(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t i = 0; i < keep.size(); ++i) faces.row(static_cast<Eigen::Index>(i)) = sphere.faces.row(keep[i]);
  sphere.faces = faces;
  test::add_normal_noise(sphere, 0.3, 1);
  const MeshTopology topo = MeshTopology::build(sphere);
  std::vector<std::uint8_t> stairs(sphere.num_vertices(), 0);
  for (std::size_t v = 0; v < stairs.size(); ++v) stairs[v] = sphere.vertices(static_cast<Eigen::Index>(v), 2) < -8.0;
  Mesh smoothed = sphere;
  const auto report = staircase_laplacian(smoothed, topo, {}, stairs);
  EXPECT_GT(report.staircase_vertices, 0u);
  EXPECT_GT(report.d_max, 10.0);
  double near_move = 0.0;
  for (std::size_t v = 0; v < stairs.size(); ++v) {
    const double move =
        (smoothed.vertices.row(static_cast<Eigen::Index>(v)) - sphere.vertices.row(static_cast<Eigen::Index>(v)))
            .norm();
    if (topo.boundary_vertex[v]) {
      EXPECT_EQ(move, 0.0);
    }
    if (stairs[v]) near_move = std::max(near_move, move);
  }
  EXPECT_GT(near_move, 0.05);
  // No face turned over.
  const Positions before = face_normals(sphere), after = face_normals(smoothed);
  for (Eigen::Index f = 0; f < before.rows(); ++f) EXPECT_GT(before.row(f).dot(after.row(f)), 0.0);
  // Without staircases nothing moves.
  Mesh untouched = sphere;
  staircase_laplacian(untouched, topo, {}, std::vector<std::uint8_t>(stairs.size(), 0));
  EXPECT_EQ((untouched.vertices - sphere.vertices).norm(), 0.0);
}

TEST(StaircaseUnits, VolumeIsRestoredOnClosedMeshesOnly) {
  Mesh sphere = test::icosphere(10.0, 3);
  test::add_normal_noise(sphere, 0.3, 2);
  const MeshTopology topo = MeshTopology::build(sphere);
  std::vector<std::uint8_t> stairs(sphere.num_vertices(), 0);
  for (std::size_t v = 0; v < stairs.size(); ++v) stairs[v] = sphere.vertices(static_cast<Eigen::Index>(v), 2) > 5.0;
  Mesh restored = sphere, paper = sphere;
  const auto report = staircase_laplacian(restored, topo, {}, stairs);
  StaircaseLaplacianParams eq7;
  eq7.restore_volume = false;
  staircase_laplacian(paper, topo, eq7, stairs);
  EXPECT_LT(signed_volume(paper), 0.995 * signed_volume(sphere));  // the Laplacian shrinks
  EXPECT_NEAR(signed_volume(restored), signed_volume(sphere), 1e-6 * signed_volume(sphere));
  EXPECT_GT(report.volume_offset_mm, 0.0);
}

TEST(StaircaseUnits, LabelledPlyHasColouredVertices) {
  const Mesh box = grid_box(Vec3(10, 10, 10), 4);
  const MeshTopology topo = MeshTopology::build(box);
  StaircaseParams params;
  params.slice_direction = Vec3::UnitZ();
  const auto det = detect_staircases(box, topo, params);
  EXPECT_FALSE(det.estimated);
  EXPECT_GT(det.staircase_count(), 0u);
  const auto bytes = labelled_ply(box, det);
  const std::string text(bytes.begin(), bytes.end());
  const auto end = text.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  EXPECT_NE(text.find("property uchar red"), std::string::npos);
  EXPECT_EQ(bytes.size(), end + 11 + box.num_vertices() * 16 + box.num_faces() * 13);
  EXPECT_THROW(detect_staircases(Mesh{}, MeshTopology{}, params), Error);
}

}  // namespace
}  // namespace medmesh
