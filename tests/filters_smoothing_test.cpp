// Laplacian (uniform, cotangent), Taubin and windowed sinc on a noisy icosphere whose clean normals
// are known analytically, plus the cotangent-weight clamping on degenerate triangles.
#include <gtest/gtest.h>

#include <cmath>

#include "filters_test_meshes.hpp"
#include "medmesh/filters/laplacian_smoothing.hpp"
#include "medmesh/filters/laplacian_weights.hpp"
#include "medmesh/filters/taubin_smoothing.hpp"
#include "medmesh/filters/windowed_sinc.hpp"
#include "test_support.hpp"

namespace medmesh::filters {
namespace {

struct NoisySphere {
  Mesh mesh;
  MeshTopology topo;
  double error_before;
  double volume_before;
};

NoisySphere noisy_sphere() {
  NoisySphere s;
  s.mesh = test::icosphere(1.0, 4);
  test::add_normal_noise(s.mesh, 0.2 * mean_edge_length(s.mesh), 7);
  s.topo = MeshTopology::build(s.mesh);
  s.error_before = test::sphere_normal_error_deg(s.mesh);
  s.volume_before = signed_volume(s.mesh);
  return s;
}

TEST(Laplacian, UniformLowersNormalErrorAndShrinksTheSphere) {
  auto s = noisy_sphere();
  laplacian_smoothing(s.mesh, s.topo, {});
  const double error = test::sphere_normal_error_deg(s.mesh);
  std::printf("laplacian: normal error %.2f -> %.2f deg, volume ratio %.4f\n", s.error_before, error,
              signed_volume(s.mesh) / s.volume_before);
  EXPECT_LT(error, 0.5 * s.error_before);
  EXPECT_LT(signed_volume(s.mesh), 0.99 * s.volume_before);  // the known shrinkage
}

TEST(Laplacian, CotangentLowersNormalError) {
  auto s = noisy_sphere();
  LaplacianParams p;
  p.weighting = LaplacianWeighting::Cotangent;
  laplacian_smoothing(s.mesh, s.topo, p);
  const double error = test::sphere_normal_error_deg(s.mesh);
  std::printf("laplacian-cot: normal error %.2f -> %.2f deg\n", s.error_before, error);
  EXPECT_LT(error, 0.5 * s.error_before);
}

TEST(Laplacian, StepWeightsScaleTheMotionPerVertex) {
  auto s = noisy_sphere();
  const Positions before = s.mesh.vertices;
  std::vector<double> weights(s.mesh.num_vertices(), 1.0);
  for (std::size_t v = 0; v < weights.size(); v += 2) weights[v] = 0.0;  // every other vertex held
  laplacian_smoothing(s.mesh, s.topo, {}, weights);
  for (std::size_t v = 0; v < weights.size(); ++v) {
    const double moved = (s.mesh.vertices.row(v) - before.row(v)).norm();
    if (weights[v] == 0.0) {
      EXPECT_EQ(moved, 0.0);
    } else {
      EXPECT_GT(moved, 0.0);
    }
  }
}

TEST(Laplacian, BoundaryVerticesStayFixed) {
  Mesh m = test::icosphere(1.0, 3);
  m.faces.conservativeResize(m.faces.rows() - 40, 3);  // open a hole
  test::add_normal_noise(m, 0.01, 3);
  const auto topo = MeshTopology::build(m);
  const Positions before = m.vertices;
  laplacian_smoothing(m, topo, {});
  int boundary = 0;
  for (std::size_t v = 0; v < m.num_vertices(); ++v)
    if (topo.boundary_vertex[v]) {
      ++boundary;
      EXPECT_EQ((m.vertices.row(v) - before.row(v)).norm(), 0.0);
    }
  EXPECT_GT(boundary, 0);
}

TEST(Taubin, LowersNormalErrorAndKeepsVolumeWithinOnePercent) {
  auto s = noisy_sphere();
  taubin_smoothing(s.mesh, s.topo, {});
  const double error = test::sphere_normal_error_deg(s.mesh);
  const double ratio = signed_volume(s.mesh) / s.volume_before;
  std::printf("taubin: normal error %.2f -> %.2f deg, volume ratio %.4f\n", s.error_before, error, ratio);
  EXPECT_LT(error, 0.5 * s.error_before);
  EXPECT_NEAR(ratio, 1.0, 0.01);
}

TEST(WindowedSinc, LowersNormalErrorAndKeepsVolumeWithinOnePercent) {
  for (const auto window : {SincWindow::Nuttall, SincWindow::Hamming}) {
    auto s = noisy_sphere();
    WindowedSincParams p;
    p.window = window;
    windowed_sinc(s.mesh, s.topo, p);
    const double error = test::sphere_normal_error_deg(s.mesh);
    const double ratio = signed_volume(s.mesh) / s.volume_before;
    std::printf("windowed-sinc (%s): normal error %.2f -> %.2f deg, volume ratio %.5f\n",
                window == SincWindow::Nuttall ? "nuttall" : "hamming", s.error_before, error, ratio);
    EXPECT_LT(error, 0.5 * s.error_before);
    EXPECT_NEAR(ratio, 1.0, 0.01);
  }
}

TEST(WindowedSinc, TransferFunctionIsOneAtThePassBand) {
  for (const double pass_band : {0.01, 0.1, 0.5}) {
    WindowedSincParams p;
    p.pass_band = pass_band;
    const auto c = windowed_sinc_coefficients(p);
    ASSERT_EQ(c.size(), 21u);
    const double theta = std::acos(1.0 - 0.5 * pass_band);
    double f = 0.0;
    for (std::size_t i = 0; i < c.size(); ++i) f += c[i] * std::cos(static_cast<double>(i) * theta);
    EXPECT_NEAR(f, 1.0, 1e-3) << "pass band " << pass_band;
  }
}

TEST(WindowedSinc, NormalizationMakesTheResultIndependentOfPlacement) {
  // Far-from-origin patient coordinates: with normalisation the filter commutes with translation.
  auto a = noisy_sphere();
  auto b = noisy_sphere();
  const Vec3 offset(250.0, -130.0, 900.0);
  b.mesh.vertices.rowwise() += offset.transpose();
  windowed_sinc(a.mesh, a.topo, {});
  windowed_sinc(b.mesh, b.topo, {});
  b.mesh.vertices.rowwise() -= offset.transpose();
  EXPECT_LT((a.mesh.vertices - b.mesh.vertices).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(WindowedSinc, BoundaryIsFixedOrSmoothedAlongItself) {
  Mesh open = test::icosphere(1.0, 3);
  open.faces.conservativeResize(open.faces.rows() - 40, 3);  // a hole with a jagged rim
  test::add_normal_noise(open, 0.01, 3);
  const auto topo = MeshTopology::build(open);
  for (const bool smooth_boundary : {false, true}) {
    Mesh m = open;
    WindowedSincParams p;
    p.boundary_smoothing = smooth_boundary;
    windowed_sinc(m, topo, p);
    ASSERT_TRUE(m.vertices.allFinite());
    int moved = 0;
    for (std::size_t v = 0; v < m.num_vertices(); ++v)
      if (topo.boundary_vertex[v]) moved += (m.vertices.row(v) - open.vertices.row(v)).norm() > 0;
    if (smooth_boundary) {
      EXPECT_GT(moved, 0);
    } else {
      EXPECT_EQ(moved, 0);
    }
  }
}

TEST(CotangentWeights, SliverAndDegenerateTrianglesGiveFiniteClampedWeights) {
  // A fan around vertex 0 with a 179.4° obtuse triangle, a 0.1° sliver, a zero-area triangle
  // (collinear corners) and a triangle with two coincident corners.
  Mesh m;
  m.vertices.resize(7, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0.01, 0, -1, -1e-3, 0, 2, 0, 0, 2, 0, 0;
  m.faces.resize(5, 3);
  m.faces << 0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 1, 5, 1, 6, 5;
  const auto topo = MeshTopology::build(m);
  std::vector<double> w;
  laplacian_weights(m.vertices, m.faces, topo, LaplacianWeighting::Cotangent, {}, w);
  ASSERT_EQ(w.size(), topo.vertex_vertices.indices.size());
  for (std::size_t v = 0; v < topo.vertex_vertices.rows(); ++v) {
    double sum = 0.0;
    for (int e = topo.vertex_vertices.offsets[v]; e < topo.vertex_vertices.offsets[v + 1]; ++e) {
      EXPECT_TRUE(std::isfinite(w[e]));
      EXPECT_GE(w[e], 0.0);
      EXPECT_LE(w[e], 1.0);
      sum += w[e];
    }
    if (!topo.vertex_vertices.row(v).empty()) {
      EXPECT_NEAR(sum, 1.0, 1e-12) << "vertex " << v;
    }
  }
  LaplacianParams p;
  p.weighting = LaplacianWeighting::Cotangent;
  p.fix_boundary = false;
  laplacian_smoothing(m, topo, p);
  EXPECT_TRUE(m.vertices.allFinite());
}

TEST(CotangentWeights, ObtuseCornerGivesZeroAndCollapsedRingFallsBackToUniform) {
  // Triangle (0, 1, 2): corner 2 is ~157° (cot < 0, clamped to 0), corner 1 ~5.7° (cot 5).
  Mesh m;
  m.vertices.resize(6, 3);
  m.vertices << 0, 0, 0, 2, 0, 0, 1, 0.2, 0, 5, 5, 5, 6, 6, 6, 6, 6, 6;
  // Triangle (3, 4, 5) has coincident corners 4 and 5: every cotangent of vertex 3's ring is 0.
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 3, 4, 5;
  const auto topo = MeshTopology::build(m);
  std::vector<double> w;
  const std::size_t fallbacks = laplacian_weights(m.vertices, m.faces, topo, LaplacianWeighting::Cotangent, {}, w);
  EXPECT_EQ(fallbacks, 1u);
  const auto& vv = topo.vertex_vertices;
  ASSERT_EQ(vv.row(0).size(), 2u);
  EXPECT_EQ(w[vv.offsets[0]], 0.0);      // 0-1, across the obtuse corner
  EXPECT_EQ(w[vv.offsets[0] + 1], 1.0);  // 0-2
  EXPECT_EQ(w[vv.offsets[3]], 0.5);      // vertex 3: uniform fallback
  EXPECT_EQ(w[vv.offsets[3] + 1], 0.5);
}

TEST(CotangentWeights, VoxelGridDiagonalsGetZeroWeight) {
  // The pitfall behind the hc-cot divergence: right angles opposite every split-square diagonal.
  const Mesh m = test::voxel_sphere(4.0);
  const auto topo = MeshTopology::build(m);
  std::vector<double> w;
  laplacian_weights(m.vertices, m.faces, topo, LaplacianWeighting::Cotangent, {}, w);
  int diagonals = 0;
  for (std::size_t v = 0; v < topo.vertex_vertices.rows(); ++v)
    for (int e = topo.vertex_vertices.offsets[v]; e < topo.vertex_vertices.offsets[v + 1]; ++e) {
      const auto u = topo.vertex_vertices.indices[e];
      const double len = (m.vertices.row(v) - m.vertices.row(u)).norm();
      if (len > 1.2) {
        ++diagonals;
        EXPECT_NEAR(w[e], 0.0, 1e-12);
      }
    }
  EXPECT_GT(diagonals, 0);
}

}  // namespace
}  // namespace medmesh::filters
