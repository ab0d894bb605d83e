// Mean angular normal error, nearest-reference-face and same-connectivity variants.
#include <gtest/gtest.h>

#include <numbers>

#include "medmesh/error.hpp"
#include "medmesh/metrics/normal_error.hpp"
#include "test_support.hpp"

using namespace medmesh;
using namespace medmesh::metrics;

namespace {
// n x n grid over the unit square centred at the origin, normal +z.
Mesh unit_square(int n) { return test::grid_mesh(n, 1.0 / n, Vec3(-0.5, -0.5, 0)); }

Mesh rotated_about_x(Mesh m, double degrees) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(degrees * std::numbers::pi / 180, Vec3::UnitX()).toRotationMatrix();
  m.vertices = (m.vertices * r.transpose()).eval();
  return m;
}
}  // namespace

TEST(NormalError, ZeroAgainstItself) {
  const Mesh s = test::icosphere(1.0, 4);
  const auto e = normal_error(s, s);
  EXPECT_EQ(e.faces, s.num_faces());
  EXPECT_LT(e.mean_deg, 1e-5);
  EXPECT_LT(normal_error_same_connectivity(s, s).rms_deg, 1e-5);
}

TEST(NormalError, SquareTiltedByTenDegrees) {
  const Mesh flat = unit_square(8);
  const Mesh tilted = rotated_about_x(flat, 10.0);
  const auto nearest = normal_error(tilted, flat);
  EXPECT_NEAR(nearest.mean_deg, 10.0, 1e-9);
  EXPECT_NEAR(nearest.rms_deg, 10.0, 1e-9);
  EXPECT_NEAR(normal_error_same_connectivity(tilted, flat).mean_deg, 10.0, 1e-9);
}

TEST(NormalError, NearestFaceIgnoresConnectivity) {
  // Same flat plane, different triangulations: no normal error at all.
  const auto e = normal_error(unit_square(3), unit_square(7));
  EXPECT_LT(e.mean_deg, 1e-6);
  // Reversed orientation reads as 180°.
  Mesh flipped = unit_square(3);
  flipped.faces.col(1).swap(flipped.faces.col(2));
  EXPECT_NEAR(normal_error(flipped, unit_square(7)).mean_deg, 180.0, 1e-6);
}

TEST(NormalError, SameConnectivityNeedsEqualFaceCounts) {
  try {
    normal_error_same_connectivity(unit_square(3), unit_square(4));
    FAIL() << "expected InvalidArgument";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
  }
}
