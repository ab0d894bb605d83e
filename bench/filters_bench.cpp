// Every comparison filter at its defaults on a noisy closed ~1M-face mesh (a torus grid), on one
// thread and on all cores. Topology is built once outside the timing, as apply_filter does once.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include <tbb/global_control.h>
#include <tbb/info.h>

#include "medmesh/filters/bilateral_normal_filter.hpp"
#include "medmesh/filters/hc_smoothing.hpp"
#include "medmesh/filters/laplacian_smoothing.hpp"
#include "medmesh/filters/taubin_smoothing.hpp"
#include "medmesh/filters/unilateral_normal_filter.hpp"
#include "medmesh/filters/vertex_update.hpp"
#include "medmesh/filters/windowed_sinc.hpp"

namespace {

using namespace medmesh;
using namespace medmesh::filters;

// Torus with radii 60 and 20 mm, an n × m vertex grid split into 2nm triangles, radial noise of
// 0.2 mean edge lengths.
const Mesh& noisy_torus() {
  static const Mesh mesh = [] {
    const int n = 1000, m = 500;
    Mesh t;
    t.vertices.resize(n * m, 3);
    std::mt19937 rng(1);
    std::normal_distribution<double> noise(0.0, 0.2 * 2 * M_PI * 20.0 / m);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j) {
        const double u = 2 * M_PI * i / n, v = 2 * M_PI * j / m, r = 20.0 + noise(rng);
        t.vertices.row(i * m + j) << (60.0 + r * std::cos(v)) * std::cos(u), (60.0 + r * std::cos(v)) * std::sin(u),
            r * std::sin(v);
      }
    t.faces.resize(2 * n * m, 3);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j) {
        const int a = i * m + j, b = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m,
                  d = i * m + (j + 1) % m;
        t.faces.row(2 * (i * m + j)) << a, b, c;
        t.faces.row(2 * (i * m + j) + 1) << a, c, d;
      }
    return t;
  }();
  return mesh;
}

const MeshTopology& torus_topology() {
  static const MeshTopology topo = MeshTopology::build(noisy_torus());
  return topo;
}

// state.range(0): number of threads, 0 = all cores.
void run_filter(benchmark::State& state, void (*f)(Mesh&, const MeshTopology&)) {
  const int threads = static_cast<int>(state.range(0));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            threads > 0 ? threads : tbb::info::default_concurrency());
  const Mesh& input = noisy_torus();
  const MeshTopology& topo = torus_topology();
  for (auto _ : state) {
    state.PauseTiming();
    Mesh m = input;
    state.ResumeTiming();
    f(m, topo);
    benchmark::DoNotOptimize(m.vertices.data());
  }
  state.counters["faces"] = static_cast<double>(input.num_faces());
}

using FilterCall = void (*)(Mesh&, const MeshTopology&);
const FilterCall laplacian = [](Mesh& m, const MeshTopology& t) { laplacian_smoothing(m, t, {}); };
const FilterCall laplacian_cot = [](Mesh& m, const MeshTopology& t) {
  LaplacianParams p;
  p.weighting = LaplacianWeighting::Cotangent;
  laplacian_smoothing(m, t, p);
};
const FilterCall taubin = [](Mesh& m, const MeshTopology& t) { taubin_smoothing(m, t, {}); };
const FilterCall hc = [](Mesh& m, const MeshTopology& t) { hc_smoothing(m, t, {}); };
const FilterCall hc_cot = [](Mesh& m, const MeshTopology& t) {
  HcParams p;
  p.weighting = LaplacianWeighting::Cotangent;
  hc_smoothing(m, t, p);
};
const FilterCall unilateral_normals = [](Mesh& m, const MeshTopology& t) {
  benchmark::DoNotOptimize(unilateral_normal_filter(face_normals(m), t, {}).data());
};
const FilterCall vertex_update_10 = [](Mesh& m, const MeshTopology& t) { vertex_update(m, t, face_normals(m), {}); };
const FilterCall unilateral = [](Mesh& m, const MeshTopology& t) { unilateral_denoising(m, t, {}); };
const FilterCall bilateral = [](Mesh& m, const MeshTopology& t) { bilateral_denoising(m, t, {}); };
const FilterCall sinc = [](Mesh& m, const MeshTopology& t) { windowed_sinc(m, t, {}); };

#define MEDMESH_FILTER_BENCH(call)          \
  BENCHMARK_CAPTURE(run_filter, call, call) \
      ->Arg(1)                              \
      ->Arg(0)                              \
      ->Unit(benchmark::kMillisecond)       \
      ->UseRealTime()                       \
      ->Repetitions(3)                      \
      ->ReportAggregatesOnly(true)

MEDMESH_FILTER_BENCH(laplacian);
MEDMESH_FILTER_BENCH(laplacian_cot);
MEDMESH_FILTER_BENCH(taubin);
MEDMESH_FILTER_BENCH(hc);
MEDMESH_FILTER_BENCH(hc_cot);
MEDMESH_FILTER_BENCH(unilateral_normals);
MEDMESH_FILTER_BENCH(vertex_update_10);
MEDMESH_FILTER_BENCH(unilateral);
MEDMESH_FILTER_BENCH(bilateral);
MEDMESH_FILTER_BENCH(sinc);

}  // namespace
