// The slice-aware reconstruction on masks with a known answer: a sphere and an ellipsoid sliced
// 6x coarser than their in-plane pixels. It must be closer to the true surface than shape-based
// linear interpolation with the same smoothing, closed, consistent with every kept slice's
// interior pixel centres, and the consistency clamp must do what it says.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "medmesh/filters/displacement_clamp.hpp"
#include "medmesh/filters/windowed_sinc.hpp"
#include "medmesh/reconstruction/slice_aware_surface.hpp"
#include "test_support.hpp"

namespace medmesh {
namespace {

// Generalised winding number (sum of solid angles / 4π): 1 inside a closed outward mesh, 0 outside.
double winding_number(const Mesh& m, const Vec3& q) {
  double total = 0;
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
    const Vec3 a = m.vertices.row(m.faces(f, 0)).transpose() - q, b = m.vertices.row(m.faces(f, 1)).transpose() - q,
               c = m.vertices.row(m.faces(f, 2)).transpose() - q;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    total += 2 * std::atan2(a.dot(b.cross(c)), la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb);
  }
  return total / (4 * std::numbers::pi);
}

Mesh linear_with_same_smoothing(const MaskVolume& mask) {
  Mesh m = volume::shape_interpolated_surface(mask, {});
  filters::windowed_sinc(m, MeshTopology::build(m), reconstruction::SliceAwareParams{}.smoothing);
  return m;
}

TEST(SliceAware, CloserToTheTrueSurfaceThanLinearInterpolation) {
  for (const Vec3& semi : {Vec3(9, 9, 9), Vec3(11, 8, 7)}) {
    SCOPED_TRACE(semi.transpose());
    const Vec3 centre(13, 13, 13);
    const MaskVolume mask = test::ellipsoid_mask(semi, 3.0, centre);
    const Mesh ours = reconstruction::slice_aware_surface(mask);
    const double e_ours = test::mean_ellipsoid_error(ours, semi, centre);
    const double e_linear = test::mean_ellipsoid_error(linear_with_same_smoothing(mask), semi, centre);
    EXPECT_LT(e_ours, 0.85 * e_linear) << "slice-aware " << e_ours << " mm, linear " << e_linear << " mm";
    EXPECT_LT(e_ours, 0.2);  // a sixth of the 3 mm slice spacing, half a pixel
  }
}

TEST(SliceAware, TheConstrainedImplicitStageEarnsItsPlace) {
  for (const Vec3& semi : {Vec3(9, 9, 9), Vec3(11, 8, 7)}) {
    SCOPED_TRACE(semi.transpose());
    const Vec3 centre(13, 13, 13);
    const MaskVolume mask = test::ellipsoid_mask(semi, 3.0, centre);
    reconstruction::SliceAwareParams without;
    without.implicit.reset();
    const double e_with = test::mean_ellipsoid_error(reconstruction::slice_aware_surface(mask), semi, centre);
    const double e_without =
        test::mean_ellipsoid_error(reconstruction::slice_aware_surface(mask, without), semi, centre);
    EXPECT_LT(e_with, 0.96 * e_without) << "with " << e_with << " mm, without " << e_without << " mm";
  }
}

TEST(SliceAware, ClosedAndConsistentWithTheKeptSlices) {
  const Vec3 semi(10, 7, 8), centre(12, 12, 12);
  const MaskVolume mask = test::ellipsoid_mask(semi, 3.0, centre);
  const Mesh m = reconstruction::slice_aware_surface(mask);
  const MeshTopology topo = MeshTopology::build(m);
  EXPECT_EQ(std::count(topo.boundary_vertex.begin(), topo.boundary_vertex.end(), 1), 0) << "open edges";
  EXPECT_GT(signed_volume(m), 0);
  // Every kept-slice pixel whose four in-plane neighbours share its label keeps its side.
  std::size_t checked = 0, wrong = 0;
  for (std::int64_t k = 0; k < mask.dims[2]; ++k)
    for (std::int64_t j = 1; j + 1 < mask.dims[1]; ++j)
      for (std::int64_t i = 1; i + 1 < mask.dims[0]; ++i) {
        const std::int32_t l = mask.at(i, j, k);
        if (mask.at(i - 1, j, k) != l || mask.at(i + 1, j, k) != l || mask.at(i, j - 1, k) != l ||
            mask.at(i, j + 1, k) != l)
          continue;
        const Vec3 p = (mask.voxel_to_world * Eigen::Vector4d(double(i), double(j), double(k), 1)).head<3>();
        if ((p - centre).cwiseQuotient(semi).norm() > 1.3) continue;  // far outside: trivially right, skip the cost
        ++checked;
        wrong += (winding_number(m, p) > 0.5) != (l != 0);
      }
  EXPECT_GT(checked, 1000u);
  EXPECT_EQ(wrong, 0u) << "of " << checked;
}

TEST(SliceAware, ClampKeepsEveryVertexInItsBox) {
  Mesh m = test::icosphere(5.0, 3);
  const Positions before = m.vertices;
  m.vertices.col(0).array() += 0.8;   // out of the box along x
  m.vertices.col(2).array() -= 0.05;  // inside it along z
  filters::DisplacementBox box;
  box.half_extent_mm = Vec3(0.25, 0.25, 0.1);
  EXPECT_EQ(filters::clamp_displacement(m, before, box), m.num_vertices());
  const Positions d = m.vertices - before;
  EXPECT_NEAR(d.col(0).maxCoeff(), 0.25, 1e-12);
  EXPECT_NEAR(d.col(0).minCoeff(), 0.25, 1e-12);
  EXPECT_NEAR(d.col(2).minCoeff(), -0.05, 1e-12);
  EXPECT_NEAR(d.col(1).cwiseAbs().maxCoeff(), 0.0, 1e-12);
}

}  // namespace
}  // namespace medmesh
