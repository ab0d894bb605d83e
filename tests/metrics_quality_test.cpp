// Aspect ratio, volume, flips, self-intersections and mean-curvature smoothness on shapes with
// known answers.
#include <gtest/gtest.h>

#include <cmath>

#include "medmesh/error.hpp"
#include "medmesh/metrics/aspect_ratio.hpp"
#include "medmesh/metrics/flipped_faces.hpp"
#include "medmesh/metrics/mean_curvature.hpp"
#include "medmesh/metrics/self_intersections.hpp"
#include "medmesh/metrics/volume_ratio.hpp"
#include "test_support.hpp"

using namespace medmesh;
using namespace medmesh::metrics;

namespace {
Mesh unit_cube() {
  Mesh m;
  m.vertices.resize(8, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1;
  m.faces.resize(12, 3);
  m.faces << 0, 2, 1, 0, 3, 2,  // bottom, -z
      4, 5, 6, 4, 6, 7,         // top, +z
      0, 1, 5, 0, 5, 4,         // front, -y
      2, 3, 7, 2, 7, 6,         // back, +y
      1, 2, 6, 1, 6, 5,         // right, +x
      0, 4, 7, 0, 7, 3;         // left, -x
  return m;
}

Mesh merged(const Mesh& a, const Mesh& b) {
  Mesh m;
  m.vertices.resize(a.vertices.rows() + b.vertices.rows(), 3);
  m.vertices << a.vertices, b.vertices;
  m.faces.resize(a.faces.rows() + b.faces.rows(), 3);
  m.faces << a.faces, (b.faces.array() + static_cast<std::int32_t>(a.vertices.rows())).matrix();
  return m;
}

}  // namespace

TEST(AspectRatio, KnownTriangles) {
  const Vec3 o(0, 0, 0), x(1, 0, 0), y(0, 1, 0);
  const Vec3 apex(0.5, std::sqrt(3.0) / 2, 0);
  EXPECT_NEAR(radius_ratio(o, x, apex), 1.0, 1e-12);
  EXPECT_NEAR(shape_measure(o, x, apex), 1.0, 1e-12);
  // Right isosceles: 2r/R = 2√2 − 2, 4√3A/Σl² = √3/2.
  EXPECT_NEAR(radius_ratio(o, x, y), 2 * std::sqrt(2.0) - 2, 1e-12);
  EXPECT_NEAR(shape_measure(o, x, y), std::sqrt(3.0) / 2, 1e-12);
  // Degenerate: collinear corners and a repeated corner.
  EXPECT_EQ(radius_ratio(o, x, Vec3(2, 0, 0)), 0.0);
  EXPECT_EQ(shape_measure(o, x, Vec3(2, 0, 0)), 0.0);
  EXPECT_EQ(radius_ratio(o, o, x), 0.0);
  EXPECT_EQ(shape_measure(o, o, o), 0.0);
}

TEST(AspectRatio, MeshHistogramAndShareBelowPointTwo) {
  // Grid of right isosceles triangles (q ≈ 0.83) plus one sliver (q ≈ 0).
  Mesh m = test::grid_mesh(2);
  m.vertices.conservativeResize(m.vertices.rows() + 3, 3);
  m.vertices.bottomRows(3) << 0, 0, 5, 1, 0, 5, 0.5, 0.01, 5;
  m.faces.conservativeResize(m.faces.rows() + 1, 3);
  m.faces.bottomRows(1) << 9, 10, 11;
  const auto r = aspect_ratio(m);
  EXPECT_NEAR(r.histogram_percent[8], 800.0 / 9, 1e-9);
  EXPECT_NEAR(r.histogram_percent[0], 100.0 / 9, 1e-9);
  EXPECT_NEAR(r.share_below_0_2, 1.0 / 9, 1e-12);
  EXPECT_LT(r.min_q, 0.05);
  EXPECT_NEAR(r.mean_q, (8 * (2 * std::sqrt(2.0) - 2) + r.min_q) / 9, 1e-12);
}

TEST(Volume, UnitCubeAndOrientation) {
  const Mesh cube = unit_cube();
  auto v = volume_ratio(cube, cube);
  EXPECT_NEAR(v.result, 1.0, 1e-12);
  EXPECT_NEAR(v.ratio, 1.0, 1e-12);
  EXPECT_TRUE(v.result_outward);
  Mesh inverted = cube;
  inverted.faces.col(1).swap(inverted.faces.col(2));
  v = volume_ratio(inverted, cube);
  EXPECT_NEAR(v.result_signed, -1.0, 1e-12);
  EXPECT_NEAR(v.ratio, 1.0, 1e-12);
  EXPECT_FALSE(v.result_outward);
  Mesh doubled = cube;
  doubled.vertices *= 2.0;
  EXPECT_NEAR(volume_ratio(doubled, cube).ratio, 8.0, 1e-12);
}

TEST(FlippedFaces, CountsNormalsThatTurnedOver) {
  const Mesh input = test::grid_mesh(4);
  EXPECT_EQ(count_flipped_faces(input, input), 0u);
  Mesh mirrored = input;
  mirrored.vertices.col(0) *= -1.0;  // a reflection flips every face
  EXPECT_EQ(count_flipped_faces(mirrored, input), input.num_faces());
  Mesh pushed = input;
  pushed.vertices.row(6) << 3.5, 1.2, 0;  // interior vertex (1,1) dragged across its ring
  const auto flipped = count_flipped_faces(pushed, input);
  EXPECT_GT(flipped, 0u);
  EXPECT_LE(flipped, 6u);  // only the ring of the moved vertex
  try {
    count_flipped_faces(test::grid_mesh(3), input);
    FAIL() << "expected InvalidArgument";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
  }
}

TEST(SelfIntersections, CleanSphereHasNone) {
  const auto r = self_intersections(test::icosphere(1.0, 3));
  EXPECT_EQ(r.pairs, 0u);
  EXPECT_FALSE(r.skipped);
  EXPECT_FALSE(r.capped);
  EXPECT_EQ(r.faces_not_tested, 0u);
}

TEST(SelfIntersections, InterpenetratingSpheresIntersect) {
  const Mesh both = merged(test::icosphere(1.0, 3), test::icosphere(1.0, 3, Vec3(1.0, 0.1, 0.05)));
  const auto r = self_intersections(both);
  EXPECT_GT(r.pairs, 20u);  // the intersection circle crosses dozens of face pairs
  EXPECT_FALSE(r.capped);
  const auto capped = self_intersections(both, {.max_pairs = 5});
  EXPECT_EQ(capped.pairs, 5u);
  EXPECT_TRUE(capped.capped);
  EXPECT_TRUE(self_intersections(both, {.max_faces = 100}).skipped);
}

TEST(Smoothness, SphereMeanCurvatureIsOneOverRadius) {
  for (double radius : {0.5, 2.0}) {
    const Mesh s = test::icosphere(radius, 4);
    EXPECT_NEAR(smoothness_rms(s) * radius, 1.0, 0.02) << "radius " << radius;
  }
}

TEST(Smoothness, PlaneIsFlatAndBoundaryIsExcluded) {
  const Mesh g = test::grid_mesh(4);
  const Eigen::VectorXd h = mean_curvature(g);
  EXPECT_TRUE(std::isnan(h(0)));  // corner, on the boundary
  EXPECT_NEAR(h(6), 0.0, 1e-12);  // interior vertex (1,1)
  EXPECT_NEAR(smoothness_rms(g), 0.0, 1e-12);
}
