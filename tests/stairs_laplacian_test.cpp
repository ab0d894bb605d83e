// Staircase-sensitive Laplacian on phantom pairs (issue 3): normal error against the reference,
// volume ratio, side by side with the plain cotangent Laplacian and Taubin, far-vertex movement.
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
  return n ? sum / n : 0.0;
}

TEST(StairsLaplacian, Explore) {
  const double hr = std::getenv("HR") ? std::atof(std::getenv("HR")) : 1.0;
  for (auto kind : {synth::PhantomKind::Blob, synth::PhantomKind::Torus, synth::PhantomKind::Sphere,
                    synth::PhantomKind::Bone, synth::PhantomKind::Vessels, synth::PhantomKind::Sheet})
    for (int k : {3, 5}) {
      auto phantom = synth::make_phantom(kind, 7);
      const auto pair = test::small_pair(*phantom, k, hr);
      const MeshTopology topo = MeshTopology::build(pair.coarse);
      const auto det = detect_staircases(pair.coarse, topo);
      const metrics::TriangleIndex index(pair.reference);
      const double e0 = metrics::normal_error(pair.coarse, pair.reference, index).mean_deg;
      auto report = [&](const char* name, const Mesh& m) {
        std::printf("  %-22s err=%.2f (%.2fx) vol=%.4f\n", name, metrics::normal_error(m, pair.reference, index).mean_deg,
                    metrics::normal_error(m, pair.reference, index).mean_deg / e0, metrics::volume_ratio(m, pair.reference).ratio);
      };
      std::printf("%s k=%d err0=%.2f vol0=%.4f stairs=%zu\n", synth::to_string(kind), k, e0,
                  metrics::volume_ratio(pair.coarse, pair.reference).ratio, det.staircase_count());
      StaircaseLaplacianParams gp;
      Mesh g = pair.coarse;
      const auto rep = staircase_laplacian(g, topo, gp, det.staircase);
      report("staircase global", g);
      double dmax = 0;
      const auto lam = staircase_step_weights(pair.coarse.vertices, det.staircase, gp, &dmax);
      std::vector<std::uint8_t> far(lam.size());
      for (std::size_t v = 0; v < lam.size(); ++v) far[v] = (1 - lam[v]) * dmax > 3.0;
      for (double t : {2.0, 3.0, 5.0}) {
        StaircaseLaplacianParams lp;
        lp.falloff = StaircaseFalloff::Local;
        lp.local_radius_mm = t;
        Mesh l = pair.coarse;
        staircase_laplacian(l, topo, lp, det.staircase);
        char name[64];
        std::snprintf(name, sizeof name, "staircase local t=%.0f", t);
        report(name, l);
      }
      Mesh c = pair.coarse, u = pair.coarse, tb = pair.coarse;
      filters::LaplacianParams cp{.iterations = 5, .lambda = 1.0, .weighting = filters::LaplacianWeighting::Cotangent, .cot = {}};
      filters::laplacian_smoothing(c, topo, cp);
      report("cot laplacian", c);
      filters::LaplacianParams up{.iterations = 5, .lambda = 1.0, .weighting = filters::LaplacianWeighting::Uniform, .cot = {}};
      filters::laplacian_smoothing(u, topo, up);
      report("uniform laplacian", u);
      filters::TaubinParams tp;
      tp.iterations = 5;
      tp.weighting = filters::LaplacianWeighting::Cotangent;
      filters::taubin_smoothing(tb, topo, tp);
      report("taubin cot", tb);
      std::printf("  far(>3mm)=%zu move global=%.3f uniform=%.3f ratio=%.3f reverted=%zu dmax=%.1f\n",
                  std::count(far.begin(), far.end(), 1), mean_move(g, pair.coarse, far), mean_move(u, pair.coarse, far),
                  mean_move(g, pair.coarse, far) / mean_move(u, pair.coarse, far), rep.reverted_vertices, dmax);
    }
}

}  // namespace
}  // namespace medmesh
