// metrics: evaluate() on two ~1M-face meshes of a 50 mm sphere (reference) and a bumpy sphere at
// another resolution (result), plus its two dominant parts, the index build and self-intersections.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>

#include "medmesh/metrics/evaluate.hpp"
#include "medmesh/metrics/self_intersections.hpp"
#include "medmesh/metrics/triangle_index.hpp"

namespace {

// Latitude-longitude sphere with pole vertices; radius(θ, φ) shapes it; 2·lon·(lat−1) faces.
template <class Radius>
medmesh::Mesh lat_long_sphere(int lat, int lon, Radius&& radius) {
  const double pi = std::numbers::pi;
  medmesh::Mesh m;
  m.vertices.resize(2 + (lat - 1) * lon, 3);
  m.vertices.row(0) << 0, 0, radius(0.0, 0.0);
  m.vertices.row(1) << 0, 0, -radius(pi, 0.0);
  for (int i = 1; i < lat; ++i)
    for (int j = 0; j < lon; ++j) {
      const double theta = pi * i / lat, phi = 2 * pi * j / lon, r = radius(theta, phi);
      m.vertices.row(2 + (i - 1) * lon + j) << r * std::sin(theta) * std::cos(phi), r * std::sin(theta) * std::sin(phi),
          r * std::cos(theta);
    }
  auto v = [&](int i, int j) { return 2 + (i - 1) * lon + (j % lon); };
  m.faces.resize(2 * lon * (lat - 1), 3);
  int f = 0;
  for (int j = 0; j < lon; ++j) {
    m.faces.row(f++) << 0, v(1, j), v(1, j + 1);
    m.faces.row(f++) << 1, v(lat - 1, j + 1), v(lat - 1, j);
  }
  for (int i = 1; i + 1 < lat; ++i)
    for (int j = 0; j < lon; ++j) {
      m.faces.row(f++) << v(i, j), v(i + 1, j), v(i + 1, j + 1);
      m.faces.row(f++) << v(i, j), v(i + 1, j + 1), v(i, j + 1);
    }
  return m;
}

const medmesh::Mesh& reference_mesh() {
  static const auto m = lat_long_sphere(500, 1000, [](double, double) { return 50.0; });
  return m;
}
const medmesh::Mesh& result_mesh() {
  static const auto m = lat_long_sphere(
      640, 800, [](double theta, double phi) { return 50.0 + 0.5 * std::sin(5 * theta) * std::cos(3 * phi); });
  return m;
}

void BM_Evaluate1M(benchmark::State& state) {
  const auto& result = result_mesh();
  const auto& reference = reference_mesh();
  medmesh::metrics::EvalReport report;
  for (auto _ : state) benchmark::DoNotOptimize(report = medmesh::metrics::evaluate(result, reference));
  state.counters["result_faces"] = static_cast<double>(result.num_faces());
  state.counters["reference_faces"] = static_cast<double>(reference.num_faces());
  state.counters["hausdorff_mm"] = report.distance.symmetric.max;
  state.counters["mean_mm"] = report.distance.symmetric.mean;
}
BENCHMARK(BM_Evaluate1M)->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true);

void BM_TriangleIndexBuild1M(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(medmesh::metrics::TriangleIndex(reference_mesh()));
}
BENCHMARK(BM_TriangleIndexBuild1M)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

void BM_SelfIntersections1M(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(medmesh::metrics::self_intersections(result_mesh()));
}
BENCHMARK(BM_SelfIntersections1M)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

}  // namespace
