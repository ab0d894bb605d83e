// Staircase-sensitive Laplacian on phantom pairs (issue 3): mean angular normal error against the
// reference, volume ratio, side by side with the plain cotangent Laplacian and Taubin at equal
// iterations, and how far vertices away from staircases move compared with a uniform Laplacian.
#include <gtest/gtest.h>

#include <cstdio>

#include "medmesh/filters/laplacian_smoothing.hpp"
#include "medmesh/filters/taubin_smoothing.hpp"
#include "medmesh/metrics/normal_error.hpp"
#include "medmesh/metrics/volume_ratio.hpp"
#include "medmesh/staircase/detect_staircases.hpp"
#include "medmesh/staircase/staircase_laplacian.hpp"
#include "stairs_support.hpp"
#include "test_support.hpp"

namespace medmesh {
namespace {

using namespace staircase;

double mean_move(const Mesh& a, const Mesh& b, const std::vector<std::uint8_t>& mask) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t v = 0; v < a.num_vertices(); ++v)
    if (mask[v]) sum += (a.vertices.row(v) - b.vertices.row(v)).norm(), ++n;
  return n ? sum / double(n) : 0.0;
}

struct Row {
  double error_ratio, volume;
};

Row score(const Mesh& m, const synth::SynthPair& pair, const metrics::TriangleIndex& index, double e0) {
  return {metrics::normal_error(m, pair.reference, index).mean_deg / e0, metrics::volume_ratio(m, pair.reference).ratio};
}

// Organ-like, featureless-to-mildly-featured phantoms at 0.5 mm (slices 1.5 and 2.5 mm apart).
TEST(StairsLaplacian, LowersNormalErrorKeepsVolumeAndLeavesFarVerticesAlone) {
  const int iterations = StaircaseLaplacianParams{}.iterations;
  for (auto kind : {synth::PhantomKind::Blob, synth::PhantomKind::Sphere, synth::PhantomKind::Bone})
    for (int k : {3, 5}) {
      auto phantom = synth::make_phantom(kind, 7);
      const auto pair = test::small_pair(*phantom, k, 0.5);
      const MeshTopology topo = MeshTopology::build(pair.coarse);
      const auto det = detect_staircases(pair.coarse, topo);
      const metrics::TriangleIndex index(pair.reference);
      const double e0 = metrics::normal_error(pair.coarse, pair.reference, index).mean_deg;

      Mesh stairs = pair.coarse, cot = pair.coarse, uniform = pair.coarse, taubin = pair.coarse;
      const StaircaseLaplacianParams params;
      const auto report = staircase_laplacian(stairs, topo, params, det.staircase);
      filters::LaplacianParams plain{.iterations = iterations, .lambda = 1.0,
                                     .weighting = filters::LaplacianWeighting::Cotangent, .cot = {}};
      filters::laplacian_smoothing(cot, topo, plain);
      plain.weighting = filters::LaplacianWeighting::Uniform;
      filters::laplacian_smoothing(uniform, topo, plain);
      filters::TaubinParams tp;
      tp.iterations = iterations;
      tp.weighting = filters::LaplacianWeighting::Cotangent;
      filters::taubin_smoothing(taubin, topo, tp);

      // Far: more than 3 mm from every staircase vertex.
      double d_max = 0.0;
      const auto lambda = staircase_step_weights(pair.coarse.vertices, det.staircase, params, &d_max);
      std::vector<std::uint8_t> far(lambda.size());
      for (std::size_t v = 0; v < lambda.size(); ++v) far[v] = (1.0 - lambda[v]) * d_max > 3.0;
      const auto n_far = static_cast<std::size_t>(std::count(far.begin(), far.end(), 1));
      const double move_ratio = mean_move(stairs, pair.coarse, far) / mean_move(uniform, pair.coarse, far);

      const Row s = score(stairs, pair, index, e0), c = score(cot, pair, index, e0), u = score(uniform, pair, index, e0),
                t = score(taubin, pair, index, e0);
      std::printf("%-6s k=%d input %.2f deg: error ratio / volume ratio  staircase %.2f / %.4f  cotangent %.2f / %.4f  "
                  "uniform %.2f / %.4f  taubin %.2f / %.4f;  %zu far vertices move %.2fx uniform; %zu reverted\n",
                  synth::to_string(kind), k, e0, s.error_ratio, s.volume, c.error_ratio, c.volume, u.error_ratio, u.volume,
                  t.error_ratio, t.volume, n_far, move_ratio, report.reverted_vertices);
      EXPECT_LE(s.error_ratio, 0.6);
      EXPECT_GE(s.volume, 0.98);
      EXPECT_LE(s.volume, 1.02);
      EXPECT_GE(s.volume, c.volume);  // less shrinkage than the plain cotangent Laplacian
      if (n_far >= 50) {
        EXPECT_LE(move_ratio, 0.5);
      }
    }
}

}  // namespace
}  // namespace medmesh
