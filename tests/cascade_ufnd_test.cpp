// The uFND descriptor: invariant to a rigid rotation of mesh and slice direction together, frames
// that are proper rotations and round-trip normals, clear errors for missing inputs.
#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "medmesh/cascade/ufnd_descriptor.hpp"
#include "medmesh/error.hpp"
#include "test_support.hpp"

namespace medmesh::cascade {
namespace {

// A rigid rotation of the mesh and its slice direction leaves the descriptor unchanged (both frames).
TEST(Ufnd, DescriptorIsRotationInvariant) {
  Mesh mesh = test::icosphere(10.0, 3);
  test::add_normal_noise(mesh, 0.3, 5);
  const Eigen::Matrix3d rotation =
      (Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()) * Eigen::AngleAxisd(1.9, Vec3::UnitX())).toRotationMatrix();
  Mesh turned = mesh;
  turned.vertices = (mesh.vertices * rotation.transpose()).eval();
  const MeshTopology topo = MeshTopology::build(mesh);
  const Vec3 slice = Vec3(0.2, 0.1, 1.0).normalized();
  for (const auto frame : {DescriptorFrame::SliceAware, DescriptorFrame::NeighbourhoodTensor}) {
    UfndParams params;
    params.frame = frame;
    const auto a = ufnd_descriptors(mesh, topo, face_normals(mesh), params, slice);
    const auto b = ufnd_descriptors(turned, topo, face_normals(turned), params, Vec3(rotation * slice));
    ASSERT_EQ(a.features.cols(), params.dims());
    EXPECT_LT((a.features - b.features).cwiseAbs().maxCoeff(), 2e-4);
    // The opposite slice direction gives the same frame.
    const auto c = ufnd_descriptors(mesh, topo, face_normals(mesh), params, Vec3(-slice));
    EXPECT_LT((a.features - c.features).cwiseAbs().maxCoeff(), 2e-4);
  }
}

TEST(Ufnd, FramesAreProperRotationsAndRoundTripNormals) {
  Mesh mesh = test::icosphere(5.0, 2);
  test::add_normal_noise(mesh, 0.2, 9);
  const MeshTopology topo = MeshTopology::build(mesh);
  const Positions normals = face_normals(mesh);
  const auto d = ufnd_descriptors(mesh, topo, normals, {}, Vec3::UnitZ());
  for (Eigen::Index f = 0; f < d.frames.rows(); ++f) {
    const Eigen::Matrix<float, 3, 3, Eigen::RowMajor> r(d.frames.row(f).data());
    EXPECT_NEAR(r.determinant(), 1.0f, 1e-4f);
    EXPECT_LT((r.transpose() * r - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff(), 1e-4f);
    EXPECT_GT(r.col(0).cast<double>().dot(Vec3(normals.row(f))), 0.0);  // e1 on the facet's side
  }
  const Positions back = from_frame(d.frames, to_frame(d.frames, normals));
  EXPECT_LT((back - normals).cwiseAbs().maxCoeff(), 1e-5);
  // The raw component in its own frame is close to e1 = (1, 0, 0).
  EXPECT_GT(d.features.col(0).minCoeff(), 0.9f);
}

// The cascade describes faces block by block; a block is the same rows of the whole matrix, bit for
// bit, in both frames and without the raw normal.
TEST(Ufnd, BlocksAreTheRowsOfTheWholeDescriptor) {
  Mesh mesh = test::icosphere(8.0, 3);
  test::add_normal_noise(mesh, 0.25, 4);
  const MeshTopology topo = MeshTopology::build(mesh);
  const Positions normals = face_normals(mesh);
  const Vec3 slice = Vec3(0.1, -0.3, 1.0).normalized();
  for (const auto frame : {DescriptorFrame::SliceAware, DescriptorFrame::NeighbourhoodTensor})
    for (const bool raw : {true, false}) {
      UfndParams params;
      params.frame = frame;
      params.include_raw = raw;
      const UfndDescriptors whole = ufnd_descriptors(mesh, topo, normals, params, slice);
      const UfndInputs inputs(mesh, topo, normals, params, slice);
      UfndDescriptors block;
      const Eigen::Index first = 37, count = 211;
      inputs.describe(static_cast<std::size_t>(first), static_cast<std::size_t>(count), block);
      ASSERT_EQ(block.features.rows(), count);
      ASSERT_EQ(block.features.cols(), params.dims());
      EXPECT_EQ(block.features, whole.features.middleRows(first, count));
      EXPECT_EQ(block.frames, whole.frames.middleRows(first, count));
    }
}

TEST(Ufnd, RejectsMissingSliceDirectionAndBadParameters) {
  const Mesh mesh = test::icosphere(5.0, 1);
  const MeshTopology topo = MeshTopology::build(mesh);
  EXPECT_THROW(ufnd_descriptors(mesh, topo, face_normals(mesh), {}, std::nullopt), Error);
  UfndParams none;
  none.thresholds.clear();
  none.include_raw = false;
  EXPECT_THROW(ufnd_descriptors(mesh, topo, face_normals(mesh), none, Vec3::UnitZ()), Error);
}

}  // namespace
}  // namespace medmesh::cascade
