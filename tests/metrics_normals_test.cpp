// Mean angular normal error, nearest-reference-face and same-connectivity variants.
#include <gtest/gtest.h>

#include <numbers>

#include "medmesh/error.hpp"
#include "medmesh/metrics/normal_error.hpp"
#include "test_support.hpp"

using namespace medmesh;
using namespace medmesh::metrics;

namespace {
Mesh square(int n) {
  Mesh m;
  m.vertices.resize((n + 1) * (n + 1), 3);
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) m.vertices.row(i * (n + 1) + j) << double(j) / n - 0.5, double(i) / n - 0.5, 0;
  m.faces.resize(2 * n * n, 3);
  int f = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
      m.faces.row(f++) << a, b, d;
      m.faces.row(f++) << a, d, c;
    }
  return m;
}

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
  const Mesh flat = square(8);
  const Mesh tilted = rotated_about_x(flat, 10.0);
  const auto nearest = normal_error(tilted, flat);
  EXPECT_NEAR(nearest.mean_deg, 10.0, 1e-9);
  EXPECT_NEAR(nearest.rms_deg, 10.0, 1e-9);
  EXPECT_NEAR(normal_error_same_connectivity(tilted, flat).mean_deg, 10.0, 1e-9);
}

TEST(NormalError, NearestFaceIgnoresConnectivity) {
  // Same flat plane, different triangulations: no normal error at all.
  const auto e = normal_error(square(3), square(7));
  EXPECT_LT(e.mean_deg, 1e-6);
  // Reversed orientation reads as 180°.
  Mesh flipped = square(3);
  flipped.faces.col(1).swap(flipped.faces.col(2));
  EXPECT_NEAR(normal_error(flipped, square(7)).mean_deg, 180.0, 1e-6);
}

TEST(NormalError, SameConnectivityNeedsEqualFaceCounts) {
  try {
    normal_error_same_connectivity(square(3), square(4));
    FAIL() << "expected InvalidArgument";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
  }
}
