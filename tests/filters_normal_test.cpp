// Face-normal filters (Sun 2007 unilateral, Zheng 2011 bilateral) and the vertex update of the
// paper's eq. 14, on a cube (sharp 90° edges) and a sphere (analytic normals).
#include <gtest/gtest.h>

#include <cmath>

#include "filters_test_meshes.hpp"
#include "medmesh/filters/bilateral_normal_filter.hpp"
#include "medmesh/filters/unilateral_normal_filter.hpp"
#include "medmesh/filters/vertex_update.hpp"
#include "test_support.hpp"

namespace medmesh::filters {
namespace {

double angle_deg(const Vec3& a, const Vec3& b) { return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / M_PI; }

// Mean and max angle of each face normal to its exact (axis) normal; `edge_only` restricts to
// faces touching a cube edge, i.e. with a vertex-neighbour on another side.
std::pair<double, double> cube_normal_error(const Positions& normals, const Positions& exact, const MeshTopology& topo,
                                            bool edge_only) {
  double sum = 0.0, worst = 0.0;
  int count = 0;
  for (Eigen::Index f = 0; f < normals.rows(); ++f) {
    bool at_edge = false;
    for (const auto g : topo.face_faces.row(f)) at_edge |= exact.row(g).dot(exact.row(f)) < 0.5;
    if (edge_only && !at_edge) continue;
    const double a = angle_deg(normals.row(f), exact.row(f));
    sum += a;
    worst = std::max(worst, a);
    ++count;
  }
  return {sum / count, worst};
}

TEST(UnilateralNormalFilter, SmoothsCubeSidesAndKeepsTheNinetyDegreeEdges) {
  const Mesh cube = test::subdivided_cube(8);
  const auto topo = MeshTopology::build(cube);
  const Positions exact = face_normals(cube);
  const Positions noisy = test::perturbed_normals(exact, 0.15, 11);
  const Positions filtered = unilateral_normal_filter(noisy, topo, {});
  const auto [mean_before, max_before] = cube_normal_error(noisy, exact, topo, false);
  const auto [mean_after, max_after] = cube_normal_error(filtered, exact, topo, false);
  const auto [edge_mean, edge_max] = cube_normal_error(filtered, exact, topo, true);
  std::printf(
      "unilateral on cube: mean %.2f -> %.2f deg (max %.2f -> %.2f); edge faces mean %.2f "
      "max %.2f\n",
      mean_before, mean_after, max_before, max_after, edge_mean, edge_max);
  EXPECT_LT(mean_after, 0.25 * mean_before);
  // Across a 90° edge n_i·n_j ≈ 0 < T: the other side never bleeds in.
  EXPECT_LT(edge_max, 5.0);
  for (Eigen::Index f = 0; f < filtered.rows(); ++f) EXPECT_NEAR(filtered.row(f).norm(), 1.0, 1e-12);
}

TEST(UnilateralNormalFilter, ZeroNormalsStayZeroAndNeverPoisonNeighbours) {
  const Mesh cube = test::subdivided_cube(4);
  const auto topo = MeshTopology::build(cube);
  Positions normals = face_normals(cube);
  normals.row(5).setZero();  // a degenerate face
  const Positions filtered = unilateral_normal_filter(normals, topo, {});
  EXPECT_TRUE(filtered.allFinite());
  EXPECT_EQ(filtered.row(5).norm(), 0.0);
  EXPECT_NEAR(filtered.row(6).norm(), 1.0, 1e-12);
}

TEST(UnilateralNormalFilter, ReportsProgressAndCancels) {
  const Mesh cube = test::subdivided_cube(4);
  const auto topo = MeshTopology::build(cube);
  int calls = 0;
  const Progress stop_at_third([&](std::string_view, double) { return ++calls < 3; });
  try {
    unilateral_normal_filter(face_normals(cube), topo, {}, stop_at_third);
    FAIL() << "not cancelled";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Cancelled);
  }
  EXPECT_EQ(calls, 3);
}

// The bank (uFND's eight filters with a shared first sweep) must give each threshold's own filter bit
// for bit: ten thresholds (two groups, the second partial), a zero normal, one and three sweeps.
TEST(UnilateralNormalFilter, BankEqualsTheSeparateFiltersBitForBit) {
  const Mesh cube = test::subdivided_cube(6);
  const auto topo = MeshTopology::build(cube);
  Positions noisy = test::perturbed_normals(face_normals(cube), 0.3, 5);
  noisy.row(7).setZero();
  const std::vector<double> thresholds{0.05, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95};
  for (int iterations : {1, 3}) {
    const auto bank = unilateral_normal_filter_bank(noisy, topo, thresholds, iterations);
    ASSERT_EQ(bank.size(), thresholds.size());
    for (std::size_t t = 0; t < thresholds.size(); ++t) {
      const Positions alone =
          unilateral_normal_filter(noisy, topo, {.threshold = thresholds[t], .iterations = iterations});
      EXPECT_TRUE((bank[t].array() == alone.array()).all())
          << "T = " << thresholds[t] << ", " << iterations << " sweeps";
    }
  }
  int calls = 0;
  const Progress stop_at_second([&](std::string_view, double) { return ++calls < 2; });
  EXPECT_THROW(unilateral_normal_filter_bank(noisy, topo, thresholds, 3, stop_at_second), Error);
}

TEST(VertexUpdate, PerturbedSphereMovesTowardsTheSphereWithoutFlips) {
  const Mesh clean = test::icosphere(1.0, 3);
  const Positions targets = face_normals(clean);  // exact normals of the (polyhedral) sphere
  Mesh m = clean;
  test::add_normal_noise(m, 0.3 * mean_edge_length(m), 5);
  const auto topo = MeshTopology::build(m);
  // The radial error of the clean icosphere's own vertices is 0; measure against it.
  const double before = test::sphere_radial_error(m, 1.0);
  const double normal_before = test::sphere_normal_error_deg(m);
  const auto report = vertex_update(m, topo, targets, {});
  const double after = test::sphere_radial_error(m, 1.0);
  const double normal_after = test::sphere_normal_error_deg(m);
  std::printf(
      "vertex update: radial error %.4f -> %.4f, normal error %.2f -> %.2f deg, "
      "flips prevented %zu\n",
      before, after, normal_before, normal_after, report.flips_prevented);
  EXPECT_LT(after, 0.5 * before);
  EXPECT_LT(normal_after, 0.5 * normal_before);
  const Positions n = face_normals(m);
  for (Eigen::Index f = 0; f < n.rows(); ++f) EXPECT_GT(n.row(f).dot(targets.row(f)), 0.0);
}

TEST(VertexUpdate, ContradictoryTargetsNeverFlipAFace) {
  // Random targets pull faces every way; no face that starts facing its target may end up
  // turned away from it, and the guard has to step in.
  Mesh m = test::icosphere(1.0, 3);
  const auto topo = MeshTopology::build(m);
  const Positions targets = test::perturbed_normals(face_normals(m), 1.5, 9);
  std::vector<bool> facing(m.num_faces());
  const Positions n0 = face_normals(m);
  for (std::size_t f = 0; f < m.num_faces(); ++f) facing[f] = n0.row(f).dot(targets.row(f)) >= 0;
  VertexUpdateParams p;
  p.iterations = 50;
  const auto report = vertex_update(m, topo, targets, p);
  EXPECT_GT(report.flips_prevented, 0u);
  const Positions n = face_normals(m);
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    if (facing[f]) {
      EXPECT_GE(n.row(f).dot(targets.row(f)), 0.0) << "face " << f;
    }
  EXPECT_TRUE(m.vertices.allFinite());
}

TEST(VertexUpdate, RejectsTargetsOfTheWrongSize) {
  Mesh m = test::icosphere(1.0, 1);
  const auto topo = MeshTopology::build(m);
  try {
    vertex_update(m, topo, Positions::Zero(3, 3), {});
    FAIL() << "accepted 3 targets";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
  }
}

TEST(Denoising, UnilateralAndBilateralLowerTheNormalErrorOfANoisySphere) {
  for (const bool bilateral : {false, true}) {
    Mesh m = test::icosphere(1.0, 4);
    test::add_normal_noise(m, 0.2 * mean_edge_length(m), 7);
    const auto topo = MeshTopology::build(m);
    const double before = test::sphere_normal_error_deg(m);
    const double volume = signed_volume(m);
    VertexUpdateReport report;
    report = bilateral ? bilateral_denoising(m, topo, {}) : unilateral_denoising(m, topo, {});
    const double after = test::sphere_normal_error_deg(m);
    std::printf("%s: normal error %.2f -> %.2f deg, volume ratio %.4f, flips prevented %zu\n",
                bilateral ? "bilateral" : "unilateral", before, after, signed_volume(m) / volume,
                report.flips_prevented);
    EXPECT_LT(after, 0.6 * before);
    EXPECT_NEAR(signed_volume(m) / volume, 1.0, 0.02);
  }
}

TEST(Denoising, BilateralKeepsCubeEdgesSharp) {
  Mesh m = test::subdivided_cube(8);
  const Positions exact = face_normals(m);
  test::add_normal_noise(m, 0.02, 3);
  const auto topo = MeshTopology::build(m);
  const double before = cube_normal_error(face_normals(m), exact, topo, false).first;
  bilateral_denoising(m, topo, {});
  const auto [mean_after, max_after] = cube_normal_error(face_normals(m), exact, topo, true);
  std::printf("bilateral on cube: mean %.2f -> edge faces mean %.2f max %.2f deg\n", before, mean_after, max_after);
  EXPECT_LT(mean_after, 0.25 * before);
  EXPECT_LT(max_after, 5.0);
}

TEST(BilateralNormalFilter, SigmaCScaleIsTheMeanAdjacentCentroidDistance) {
  // Unit squares split on a diagonal: edge-adjacent centroids lie between √2/3 (the two halves of
  // one square) and 2/3·√2 apart; the scale follows the mesh size.
  Mesh cube = test::subdivided_cube(2);
  const auto topo = MeshTopology::build(cube);
  const double d = mean_adjacent_centroid_distance(face_centroids(cube), topo);
  EXPECT_GT(d, std::sqrt(2.0) / 3.0 - 1e-12);
  EXPECT_LT(d, 2.0 * std::sqrt(2.0) / 3.0);
  cube.vertices *= 3.0;
  EXPECT_NEAR(mean_adjacent_centroid_distance(face_centroids(cube), topo), 3.0 * d, 1e-12);
}

}  // namespace
}  // namespace medmesh::filters
