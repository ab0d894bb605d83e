// Surface distances, sampling and the triangle index on shapes with analytic answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/metrics/surface_distance.hpp"
#include "medmesh/metrics/surface_sampling.hpp"
#include "medmesh/metrics/triangle_index.hpp"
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

Positions rows(std::initializer_list<Vec3> points) {
  Positions p(static_cast<Eigen::Index>(points.size()), 3);
  Eigen::Index i = 0;
  for (const Vec3& q : points) p.row(i++) = q.transpose();
  return p;
}

// Exact distance from p to triangle abc (the plane's foot when it lies inside, else the nearest
// edge point), written without CGAL to check the index against.
double brute_distance_to_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - a).normalized();
  const Vec3 foot = p - n * n.dot(p - a);
  // Inside test of the projected foot by same-side signs.
  const auto side = [&](const Vec3& u, const Vec3& v) { return (v - u).cross(foot - u).dot(n); };
  if (side(a, b) >= 0 && side(b, c) >= 0 && side(c, a) >= 0) return std::abs(n.dot(p - a));
  const auto to_segment = [&](const Vec3& u, const Vec3& v) {
    const double t = std::clamp((p - u).dot(v - u) / (v - u).squaredNorm(), 0.0, 1.0);
    return (p - (u + t * (v - u))).norm();
  };
  return std::min({to_segment(a, b), to_segment(b, c), to_segment(c, a)});
}
}  // namespace

TEST(TriangleIndex, ClosestPointInEveryVoronoiRegionOfATriangle) {
  const TriangleIndex index(single_triangle());
  const auto hits = index.closest_points(rows({{0.2, 0.3, 2.0}, {-1, -1, 0}, {1, 1, 1}}));
  ASSERT_EQ(hits.size(), 3u);
  EXPECT_NEAR((hits[0].point - Vec3(0.2, 0.3, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR(hits[0].distance, 2.0, 1e-12);
  EXPECT_EQ(hits[0].face, 0);
  EXPECT_NEAR(hits[1].point.norm(), 0, 1e-12);
  EXPECT_NEAR(hits[1].distance, std::sqrt(2.0), 1e-12);
  // Nearest to the hypotenuse midpoint.
  EXPECT_NEAR((hits[2].point - Vec3(0.5, 0.5, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR(hits[2].distance, std::sqrt(0.5 + 1.0), 1e-12);
  EXPECT_TRUE(index.closest_points(Positions(0, 3)).empty());
}

// An obtuse, tilted triangle has all seven Voronoi regions (three corners, three edges, the face)
// at different sizes: points all around it, against the brute-force distance.
TEST(TriangleIndex, ClosestPointsAroundAnObtuseTriangleMatchBruteForce) {
  Mesh m;
  m.vertices.resize(3, 3);
  m.vertices << 0.1, -0.2, 0.3, 2.5, 0.4, -0.1, 0.9, 0.35, 0.8;
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  const TriangleIndex index(m);
  std::mt19937 random(11);
  std::uniform_real_distribution<double> coordinate(-2.0, 4.0);
  Positions queries(5000, 3);
  for (Eigen::Index i = 0; i < queries.rows(); ++i)
    queries.row(i) << coordinate(random), coordinate(random), coordinate(random);
  const auto hits = index.closest_points(queries);
  for (Eigen::Index i = 0; i < queries.rows(); ++i) {
    const Vec3 q = queries.row(i).transpose();
    const double expected = brute_distance_to_triangle(q, m.vertices.row(0), m.vertices.row(1), m.vertices.row(2));
    ASSERT_NEAR(hits[i].distance, expected, 1e-12) << "query " << i;
    ASSERT_NEAR((hits[i].point - q).norm(), expected, 1e-12) << "query " << i;
    ASSERT_NEAR(brute_distance_to_triangle(hits[i].point, m.vertices.row(0), m.vertices.row(1), m.vertices.row(2)), 0.0,
                1e-12)
        << "the closest point lies on the triangle";
  }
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
  Positions queries = face_centroids(m).bottomRows(m.faces.rows() - 1);
  queries.col(2).array() += 0.25;
  const auto hits = index.closest_points(queries);
  for (Eigen::Index f = 1; f < m.faces.rows(); ++f) {
    EXPECT_EQ(hits[f - 1].face, f);
    EXPECT_NEAR(hits[f - 1].distance, 0.25, 1e-12);
  }
}

// The hinted batch must give exact answers whatever the order of the queries: random samples on a
// larger and a smaller sphere, far points, repeated points and the mesh's own vertices, shuffled,
// against a brute-force minimum over all triangles.
TEST(TriangleIndex, BatchQueriesMatchBruteForceInAnyOrder) {
  const Mesh sphere = test::icosphere(1.0, 3);
  const TriangleIndex index(sphere);
  Positions points(2000 + 1000 + 4 + sphere.vertices.rows(), 3);
  points.topRows(2000) = sample_surface(test::icosphere(1.3, 2), 2000, 7);
  points.middleRows(2000, 1000) = sample_surface(test::icosphere(0.6, 2), 1000, 8);
  points.middleRows(3000, 4) = rows({{50, 0, 0}, {0, -80, 3}, {50, 0, 0}, {0, 0, 0}});
  points.bottomRows(sphere.vertices.rows()) = sphere.vertices;
  std::vector<Eigen::Index> shuffled(points.rows());
  std::iota(shuffled.begin(), shuffled.end(), 0);
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937(3));
  const Positions queries = points(shuffled, Eigen::all);
  const auto hits = index.closest_points(queries);
  ASSERT_EQ(hits.size(), static_cast<std::size_t>(queries.rows()));
  for (Eigen::Index i = 0; i < queries.rows(); ++i) {
    const Vec3 q = queries.row(i).transpose();
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index f = 0; f < sphere.faces.rows(); ++f)
      best = std::min(best, brute_distance_to_triangle(q, sphere.vertices.row(sphere.faces(f, 0)),
                                                       sphere.vertices.row(sphere.faces(f, 1)),
                                                       sphere.vertices.row(sphere.faces(f, 2))));
    ASSERT_NEAR(hits[i].distance, best, 1e-9) << "query " << i;
    ASSERT_NEAR((hits[i].point - q).norm(), best, 1e-9);
    const auto& F = sphere.faces;
    ASSERT_NEAR(
        brute_distance_to_triangle(q, sphere.vertices.row(F(hits[i].face, 0)), sphere.vertices.row(F(hits[i].face, 1)),
                                   sphere.vertices.row(F(hits[i].face, 2))),
        best, 1e-9)
        << "the reported face holds the closest point";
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
  const auto hits = index.closest_points(a);
  std::size_t on_first = 0;
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    EXPECT_LT(hits[i].distance, 1e-12);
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
