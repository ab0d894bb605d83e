// HC-Laplacian (Vollmer 1999) on a noisy sphere and on a staircase (voxelised sphere) surface: the
// uniform variant improves the staircase, the cotangent variant diverges (measurement in hc_smoothing.cpp).
#include <gtest/gtest.h>

#include "filters_test_meshes.hpp"
#include "medmesh/filters/hc_smoothing.hpp"
#include "test_support.hpp"

namespace medmesh::filters {
namespace {

TEST(Hc, UniformLowersNormalErrorOfANoisySphereAndKeepsItsVolume) {
  Mesh m = test::icosphere(1.0, 4);
  test::add_normal_noise(m, 0.2 * mean_edge_length(m), 7);
  const auto topo = MeshTopology::build(m);
  const double before = test::sphere_normal_error_deg(m), volume = signed_volume(m);
  hc_smoothing(m, topo, {});
  const double after = test::sphere_normal_error_deg(m);
  std::printf("hc on noisy sphere: normal error %.2f -> %.2f deg, volume ratio %.4f\n", before, after,
              signed_volume(m) / volume);
  EXPECT_LT(after, 0.5 * before);
  EXPECT_NEAR(signed_volume(m) / volume, 1.0, 0.02);
}

// The staircase of a thick-slice mask (1 × 1 × 2.5 mm voxels). Measured here: input 44.0°;
// hc 10.5° (5 its) → 4.8° (40); hc-cot 30.0° (5) → 36.1° (20) → 34.6° (40), volume 0.92 at 40 and
// 0.79 at 100. On this quad staircase hc-cot stays below the input's (large) error; on Marching
// Cubes meshes of the same mask it ends above it (see hc_smoothing.cpp).
TEST(Hc, OnAStaircaseUniformImprovesAndCotangentDiverges) {
  const Mesh input = test::voxel_sphere(12.0, Vec3(1.0, 1.0, 2.5));
  const auto topo = MeshTopology::build(input);
  ASSERT_GT(signed_volume(input), 0.0);
  const double before = test::sphere_normal_error_deg(input), volume = signed_volume(input);
  const auto run = [&](LaplacianWeighting weighting, int iterations) {
    Mesh m = input;
    HcParams p;
    p.weighting = weighting;
    p.iterations = iterations;
    hc_smoothing(m, topo, p);
    return std::pair{test::sphere_normal_error_deg(m), signed_volume(m) / volume};
  };
  const auto [hc5, hc5_volume] = run(LaplacianWeighting::Uniform, 5);
  const auto [hc40, hc40_volume] = run(LaplacianWeighting::Uniform, 40);
  const auto [cot5, cot5_volume] = run(LaplacianWeighting::Cotangent, 5);
  const auto [cot40, cot40_volume] = run(LaplacianWeighting::Cotangent, 40);
  std::printf(
      "staircase (%zu faces), normal error (volume ratio): input %.2f; hc %.2f (%.4f) at 5 "
      "its, %.2f (%.4f) at 40; hc-cot %.2f (%.4f) at 5, %.2f (%.4f) at 40\n",
      input.num_faces(), before, hc5, hc5_volume, hc40, hc40_volume, cot5, cot5_volume, cot40, cot40_volume);
  // Uniform HC converges: more iterations keep improving and the volume stays.
  EXPECT_LT(hc40, hc5);
  EXPECT_LT(hc40, 0.15 * before);
  EXPECT_NEAR(hc40_volume, 1.0, 0.02);
  // Cotangent HC does not: the error grows with the iterations and the volume drains.
  EXPECT_GT(cot40, cot5);
  EXPECT_GT(cot40, 5.0 * hc40);
  EXPECT_LT(cot40_volume, 0.95);
}

}  // namespace
}  // namespace medmesh::filters
