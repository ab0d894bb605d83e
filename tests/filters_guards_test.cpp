// The flip guard and the volume restoration shared by the staircase Laplacian and the cascade, on
// an icosphere whose right answers are known: the flipped corner goes back, the volume comes back.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/filters/flip_guard.hpp"
#include "medmesh/filters/volume_restore.hpp"
#include "test_support.hpp"

namespace medmesh {
namespace {

TEST(FlipGuard, RestoresTheCornersOfTurnedFacesAndOnlyThose) {
  const Mesh sphere = test::icosphere(10.0, 3);
  const Positions reference = face_normals(sphere);
  Positions moved = sphere.vertices;
  moved.row(0) *= -0.5;  // through the centre: every face around vertex 0 turns
  moved.row(5) *= 1.01;  // a harmless move elsewhere stays
  const std::size_t restored = filters::revert_flipped_faces(sphere.vertices, sphere.faces, reference, moved);
  EXPECT_GE(restored, 1u);
  EXPECT_EQ(Vec3(moved.row(0)), Vec3(sphere.vertices.row(0)));
  EXPECT_NEAR((Vec3(moved.row(5)) - Vec3(sphere.vertices.row(5) * 1.01)).norm(), 0.0, 1e-12);
  Mesh after = sphere;
  after.vertices = moved;
  const Positions now = face_normals(after);
  for (Eigen::Index f = 0; f < now.rows(); ++f) EXPECT_GT(now.row(f).dot(reference.row(f)), 0.0) << "face " << f;
}

TEST(FlipGuard, CollapsedFacesCountAsTurnedAndZeroReferencesNever) {
  const Mesh sphere = test::icosphere(5.0, 2);
  Positions reference = face_normals(sphere);
  Positions collapsed = sphere.vertices;
  const auto f0 = sphere.faces.row(0);
  collapsed.row(f0(1)) = collapsed.row(f0(0));  // face 0 has zero area
  Positions kept = collapsed;
  EXPECT_GE(filters::revert_flipped_faces(sphere.vertices, sphere.faces, reference, collapsed), 1u);
  EXPECT_EQ(Vec3(collapsed.row(f0(1))), Vec3(sphere.vertices.row(f0(1))));
  reference.setZero();  // nothing to compare with: nothing is restored
  EXPECT_EQ(filters::revert_flipped_faces(sphere.vertices, sphere.faces, reference, kept), 0u);
}

TEST(VolumeRestore, UniformOffsetBringsAShrunkSphereBackToItsVolume) {
  Mesh sphere = test::icosphere(10.0, 4);
  const double target = signed_volume(sphere);
  sphere.vertices *= 0.95;
  const MeshTopology topo = MeshTopology::build_vertex_rings(sphere);
  const double offset = filters::restore_volume(sphere, topo, target);
  EXPECT_NEAR(signed_volume(sphere) / target, 1.0, 1e-8);
  EXPECT_NEAR(offset, 0.5, 0.02);  // radius 9.5 → 10
  EXPECT_NEAR(test::solid_centroid(sphere).norm(), 0.0, 1e-9);
}

TEST(VolumeRestore, WeightsDecideWhichVerticesMove) {
  Mesh sphere = test::icosphere(10.0, 3);
  const double target = signed_volume(sphere) * 1.02;
  std::vector<double> weights(sphere.num_vertices(), 0.0);
  for (std::size_t v = 0; v < weights.size(); ++v)
    if (sphere.vertices(static_cast<Eigen::Index>(v), 2) > 0.0) weights[v] = 1.0;  // upper half only
  const Positions before = sphere.vertices;
  filters::restore_volume(sphere, MeshTopology::build_vertex_rings(sphere), target, weights);
  EXPECT_NEAR(signed_volume(sphere) / target, 1.0, 1e-8);
  for (Eigen::Index v = 0; v < before.rows(); ++v) {
    if (weights[static_cast<std::size_t>(v)] == 0.0) {
      EXPECT_EQ(Vec3(sphere.vertices.row(v)), Vec3(before.row(v)));
    }
  }
  EXPECT_THROW(
      filters::restore_volume(sphere, MeshTopology::build_vertex_rings(sphere), target, std::vector<double>(3, 1.0)),
      Error);
}

TEST(VolumeRestore, OpenMeshesAreLeftAlone) {
  Mesh grid = test::grid_mesh(8);
  const Positions before = grid.vertices;
  EXPECT_EQ(filters::restore_volume(grid, MeshTopology::build_vertex_rings(grid), 100.0), 0.0);
  EXPECT_EQ(grid.vertices, before);
}

}  // namespace
}  // namespace medmesh
