// Grid and mask recovery from Marching Cubes meshes, on masks whose grid is known: rotated,
// anisotropic, mirrored, written through Draco. The recovered mask's MC must put its vertices on
// exactly the upload's edge midpoints of the original grid, and meshes that are not MC meshes of a
// binary mask (smoothed, a sphere, a shifted vertex, a plain cube) must be refused with a reason.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "medmesh/filters/windowed_sinc.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/reconstruction/mc_grid_recovery.hpp"
#include "medmesh/topology/mesh_cleaning.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "test_support.hpp"

namespace medmesh::test {
namespace {

using reconstruction::recover_marching_cubes_grid;

// Two ellipsoids (one a thin rod across slices) on a grid with `affine`, in voxel coordinates.
MaskVolume two_ellipsoids(const Eigen::Matrix4d& affine) {
  MaskVolume v;
  v.dims = {40, 36, 12};
  v.voxel_to_world = affine;
  v.frame = WorldFrame::LPS;
  v.labels.assign(v.num_voxels(), 0);
  for (std::int64_t k = 0; k < v.dims[2]; ++k)
    for (std::int64_t j = 0; j < v.dims[1]; ++j)
      for (std::int64_t i = 0; i < v.dims[0]; ++i) {
        const Vec3 p{double(i), double(j), double(k)};
        const bool body = (p - Vec3(15, 17, 5.6)).cwiseQuotient(Vec3(10, 12, 4.3)).squaredNorm() < 1;
        const bool rod = (p - Vec3(32, 10, 6)).cwiseQuotient(Vec3(2.2, 2.6, 5.1)).squaredNorm() < 1;
        v.labels[v.index(i, j, k)] = body || rod;
      }
  return v;
}

Eigen::Matrix4d oblique_affine(double slice_mm, bool mirrored) {
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d rotation =
      (Eigen::AngleAxisd(0.41, Vec3(0.3, -0.5, 0.8).normalized()) * Eigen::AngleAxisd(0.2, Vec3::UnitX()))
          .toRotationMatrix();
  a.topLeftCorner<3, 3>() = rotation * Vec3(0.62, 0.62, slice_mm).asDiagonal();
  if (mirrored) a.col(0) = -a.col(0);
  a.topRightCorner<3, 1>() = Vec3(-103.7, 48.25, 311.9);
  return a;
}

std::size_t foreground(const MaskVolume& v) {
  return static_cast<std::size_t>(std::count(v.labels.begin(), v.labels.end(), 1));
}

// Doubled voxel coordinates of every vertex in the grid of `affine`; fails on any vertex further
// than 1e-4 voxel from an edge midpoint.
std::set<std::array<std::int64_t, 3>> edge_midpoints(const Mesh& mesh, const Eigen::Matrix4d& affine) {
  const Eigen::Matrix4d inverse = affine.inverse();
  std::set<std::array<std::int64_t, 3>> out;
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    const Vec3 x = (inverse * mesh.vertices.row(v).transpose().homogeneous()).head<3>() * 2.0;
    std::array<std::int64_t, 3> d;
    for (int a = 0; a < 3; ++a) {
      d[a] = std::llround(x[a]);
      EXPECT_NEAR(x[a], double(d[a]), 2e-4);
    }
    out.insert(d);
  }
  return out;
}

void expect_recovers(const MaskVolume& original, const Mesh& upload) {
  const auto recovered = recover_marching_cubes_grid(upload);
  ASSERT_TRUE(recovered.mask) << recovered.reason;
  const MaskVolume& mask = *recovered.mask;
  EXPECT_EQ(foreground(mask), foreground(original));
  EXPECT_EQ(mask.frame, original.frame);
  Vec3 expected = original.spacing(), got = mask.spacing();
  std::sort(expected.data(), expected.data() + 3);
  std::sort(got.data(), got.data() + 3);
  EXPECT_LT((expected - got).cwiseAbs().maxCoeff(), 1e-3);
  if (expected[2] > 1.5 * expected[1]) {  // isotropic grids have no slice axis to compare
    EXPECT_NEAR(std::abs(mask.slice_direction().dot(original.slice_direction())), 1.0, 1e-6);
  }
  const Mesh again = volume::marching_cubes(mask);
  EXPECT_EQ(again.num_vertices(), upload.num_vertices());
  EXPECT_EQ(edge_midpoints(again, original.voxel_to_world),
            edge_midpoints(volume::marching_cubes(original), original.voxel_to_world));
  EXPECT_GT(signed_volume(again), 0);
}

TEST(McGridRecovery, RotatedAnisotropicGridAndItsMaskComeBack) {
  const MaskVolume original = two_ellipsoids(oblique_affine(3.1, false));
  expect_recovers(original, volume::marching_cubes(original));
}

TEST(McGridRecovery, MirroredAffineAndIsotropicGrids) {
  const MaskVolume mirrored = two_ellipsoids(oblique_affine(3.1, true));
  expect_recovers(mirrored, volume::marching_cubes(mirrored));
  const MaskVolume isotropic = two_ellipsoids(oblique_affine(0.62, false));
  expect_recovers(isotropic, volume::marching_cubes(isotropic));
}

TEST(McGridRecovery, SurvivesDracoQuantisationAndFloatFiles) {
  const MaskVolume original = two_ellipsoids(oblique_affine(2.5, false));
  const Mesh mc = volume::marching_cubes(original);
  for (const auto format : {io::MeshFormat::Draco, io::MeshFormat::Stl, io::MeshFormat::Obj}) {
    io::MeshWriteOptions options;
    options.draco_position_bits = 14;
    Mesh upload = io::read_mesh(io::write_mesh(mc, format, options), format);
    topology::clean_mesh(upload);
    upload.frame = original.frame;
    const auto recovered = recover_marching_cubes_grid(upload);
    ASSERT_TRUE(recovered.mask) << io::to_string(format) << ": " << recovered.reason;
    EXPECT_EQ(foreground(*recovered.mask), foreground(original)) << io::to_string(format);
  }
}

TEST(McGridRecovery, MeshesThatAreNotMarchingCubesOfAMaskAreRefusedWithAReason) {
  const MaskVolume original = two_ellipsoids(oblique_affine(3.1, false));
  Mesh smoothed = volume::marching_cubes(original);
  filters::windowed_sinc(smoothed, MeshTopology::build(smoothed), {});
  Mesh shifted = volume::marching_cubes(original);
  shifted.vertices.row(shifted.num_vertices() / 2) += 0.3 * original.voxel_to_world.col(0).head<3>().transpose();
  Mesh cube;  // corners of one voxel: on a lattice, but MC of any mask would add edge midpoints
  cube.vertices.resize(8, 3);
  for (int c = 0; c < 8; ++c) cube.vertices.row(c) = Vec3(c & 1, (c >> 1) & 1, (c >> 2) & 1).transpose();
  cube.faces.resize(12, 3);
  cube.faces << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7,
      5;
  Mesh collapsed = volume::marching_cubes(original);  // every vertex in one point, then one far away
  collapsed.vertices.setZero();
  Mesh far = collapsed;
  far.vertices(0, 0) = 1e300;
  for (const Mesh* mesh : {&smoothed, &shifted, &cube, &collapsed, &far}) {
    const auto recovered = recover_marching_cubes_grid(*mesh);
    EXPECT_FALSE(recovered.mask);
    EXPECT_FALSE(recovered.reason.empty());
  }
  const auto sphere = recover_marching_cubes_grid(icosphere(10, 3));
  EXPECT_FALSE(sphere.mask);
  EXPECT_FALSE(sphere.reason.empty());
}

TEST(McGridRecovery, TheVoxelLimitIsCheckedBeforeTheMaskIsAllocated) {
  const MaskVolume original = two_ellipsoids(oblique_affine(3.1, false));
  const auto recovered = recover_marching_cubes_grid(volume::marching_cubes(original), {.max_voxels = 1000});
  EXPECT_FALSE(recovered.mask);
  EXPECT_NE(recovered.reason.find("over the limit of 1000"), std::string::npos) << recovered.reason;
}

}  // namespace
}  // namespace medmesh::test
