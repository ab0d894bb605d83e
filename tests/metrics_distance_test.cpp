// Surface distances, sampling and the triangle index on shapes with analytic answers.
#include <gtest/gtest.h>

#include <numeric>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/metrics/surface_distance.hpp"
#include "medmesh/metrics/surface_sampling.hpp"
#include "medmesh/metrics/triangle_index.hpp"
#include "medmesh/parallel.hpp"
#include "test_support.hpp"

using namespace medmesh;
using namespace medmesh::metrics;

namespace {

Mesh single_triangle() {
  Mesh m;
  m.vertices.resize(3, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  return m;
}
}  // namespace

TEST(TriangleIndex, ClosestPointInEveryVoronoiRegionOfATriangle) {
  const TriangleIndex index(single_triangle());
  auto interior = index.closest_point(Vec3(0.2, 0.3, 2.0));
  EXPECT_NEAR((interior.point - Vec3(0.2, 0.3, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR(interior.distance, 2.0, 1e-12);
  EXPECT_EQ(interior.face, 0);
  auto vertex = index.closest_point(Vec3(-1, -1, 0));
  EXPECT_NEAR(vertex.point.norm(), 0, 1e-12);
  EXPECT_NEAR(vertex.distance, std::sqrt(2.0), 1e-12);
  auto edge = index.closest_point(Vec3(1, 1, 1));  // nearest to the hypotenuse midpoint
  EXPECT_NEAR((edge.point - Vec3(0.5, 0.5, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR(edge.distance, std::sqrt(0.5 + 1.0), 1e-12);
}

TEST(TriangleIndex, ReportsOriginalFaceIndexSkippingZeroAreaFaces) {
  Mesh m = test::grid_mesh(4);
  // Prepend a degenerate face so the indexed triangles and the face numbers differ by one.
  Triangles faces(m.faces.rows() + 1, 3);
  faces.row(0) << 0, 1, 2;  // collinear corners
  faces.bottomRows(m.faces.rows()) = m.faces;
  m.faces = faces;
  const TriangleIndex index(m);
  EXPECT_EQ(index.num_indexed_faces(), m.num_faces() - 1);
  const Positions c = face_centroids(m);
  for (Eigen::Index f = 1; f < m.faces.rows(); ++f) {
    const auto hit = index.closest_point(Vec3(c.row(f)) + Vec3(0, 0, 0.25));
    EXPECT_EQ(hit.face, f);
    EXPECT_NEAR(hit.distance, 0.25, 1e-12);
  }
}

TEST(TriangleIndex, ParallelQueriesMatchSequentialOnes) {
  const Mesh sphere = test::icosphere(1.0, 3);
  const TriangleIndex index(sphere);
  const Positions points = sample_surface(test::icosphere(1.3, 2), 2000, 7);
  std::vector<ClosestPoint> parallel(points.rows());
  parallel_for(
      parallel.size(), [&](std::size_t i) { parallel[i] = index.closest_point(points.row(i).transpose()); }, 16);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const auto sequential = index.closest_point(points.row(i).transpose());
    ASSERT_EQ(parallel[i].face, sequential.face);
    ASSERT_EQ(parallel[i].distance, sequential.distance);
  }
}

TEST(TriangleIndex, RejectsSurfacesWithoutArea) {
  Mesh m;
  m.vertices.resize(3, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 2, 0, 0;
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  try {
    TriangleIndex index(m);
    FAIL() << "expected Unusable";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Unusable);
  }
}

TEST(SurfaceSampling, DeterministicOnTheSurfaceAndAreaUniform) {
  // Two triangles with areas 1/2 and 3/2: a quarter of the samples belong on the first.
  Mesh m;
  m.vertices.resize(6, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 5, 3, 0, 5, 0, 1, 5;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 3, 4, 5;
  const Positions a = sample_surface(m, 40000, 3);
  const Positions b = sample_surface(m, 40000, 3);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, sample_surface(m, 40000, 4));
  const TriangleIndex index(m);
  std::size_t on_first = 0;
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    EXPECT_LT(index.closest_point(a.row(i).transpose()).distance, 1e-12);
    on_first += a(i, 2) == 0.0;
  }
  EXPECT_NEAR(static_cast<double>(on_first) / a.rows(), 0.25, 0.01);
}

TEST(SurfaceDistance, SphereAgainstItselfIsZero) {
  const Mesh s = test::icosphere(1.0, 3);
  const auto r = surface_distance(s, s, {.samples = 5000});
  EXPECT_LT(r.symmetric.max, 1e-9);
  EXPECT_LT(r.symmetric.mean, 1e-9);
  EXPECT_LT(r.e_v, 1e-9);
  EXPECT_EQ(r.result_to_reference.count, s.num_vertices() + 5000);
  EXPECT_DOUBLE_EQ(r.vertex_histogram.percent[0], 100.0);
}

TEST(SurfaceDistance, ConcentricSpheresAreTheRadiusGapApart) {
  // Level 5: chordal error of the unit sphere about 2e-4, i.e. 0.2 % of the 0.1 gap (level 6
  // would be 0.05 % but takes minutes in Debug+ASan builds).
  const Mesh inner = test::icosphere(1.0, 5);
  const Mesh outer = test::icosphere(1.1, 5);
  const auto r = surface_distance(inner, outer, {.samples = 2000});
  EXPECT_NEAR(r.symmetric.mean, 0.1, 0.001);
  EXPECT_NEAR(r.symmetric.max, 0.1, 0.001);
  EXPECT_NEAR(r.result_to_reference.rms, 0.1, 0.001);
  EXPECT_NEAR(r.reference_to_result.p95, 0.1, 0.001);
  EXPECT_NEAR(r.e_v, 0.1, 0.001);
  const double total = std::accumulate(r.vertex_histogram.percent.begin(), r.vertex_histogram.percent.end(), 0.0);
  EXPECT_NEAR(total, 100.0, 1e-9);
}

TEST(SurfaceDistance, PlaneTranslatedAlongItsNormalIsTheTranslationAway) {
  const auto r = surface_distance(test::grid_mesh(20), test::grid_mesh(20, 1.0, Vec3(0, 0, 0.75)), {.samples = 5000});
  for (const auto& s : {r.result_to_reference, r.reference_to_result, r.symmetric}) {
    EXPECT_NEAR(s.mean, 0.75, 1e-12);
    EXPECT_NEAR(s.rms, 0.75, 1e-12);
    EXPECT_NEAR(s.p95, 0.75, 1e-12);
    EXPECT_NEAR(s.max, 0.75, 1e-12);
  }
}

TEST(SurfaceDistance, SummaryStatisticsOnKnownValues) {
  std::vector<double> d(100);
  std::iota(d.begin(), d.end(), 1.0);  // 1 .. 100
  const auto s = summarize_distances(d);
  EXPECT_DOUBLE_EQ(s.mean, 50.5);
  EXPECT_DOUBLE_EQ(s.max, 100.0);
  EXPECT_DOUBLE_EQ(s.p95, 95.0);
  EXPECT_NEAR(s.rms, std::sqrt(338350.0 / 100.0), 1e-12);
  const auto h = distance_histogram(d, 4, 200.0);  // bins of 50 mm
  EXPECT_DOUBLE_EQ(h.percent[0], 49.0);
  EXPECT_DOUBLE_EQ(h.percent[1], 50.0);
  EXPECT_DOUBLE_EQ(h.percent[2], 1.0);
  EXPECT_DOUBLE_EQ(h.edges.back(), 200.0);
}

TEST(SurfaceDistance, VertexErrorWeightsByIncidentArea) {
  // A flat grid with one vertex set at distance 1 and the rest at 0.
  const Mesh m = test::grid_mesh(2);
  std::vector<double> d(m.num_vertices(), 0.0);
  d[4] = 1.0;  // centre vertex: incident to 6 of the 8 half-unit triangles
  EXPECT_NEAR(vertex_error(m, d), std::sqrt(6 * 0.5 / (3 * 4.0)), 1e-12);
}
