#include <benchmark/benchmark.h>

#include "medmesh/mesh.hpp"

// Topology build on a regular grid mesh of ~1M faces.
static medmesh::Mesh grid_mesh(int n) {
  medmesh::Mesh m;
  m.vertices.resize(static_cast<Eigen::Index>(n + 1) * (n + 1), 3);
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) m.vertices.row(i * (n + 1) + j) << i, j, 0.0;
  m.faces.resize(2 * n * n, 3);
  int f = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
      m.faces.row(f++) << a, b, d;
      m.faces.row(f++) << a, d, c;
    }
  return m;
}

static void BM_TopologyBuild1M(benchmark::State& state) {
  const auto m = grid_mesh(708);
  for (auto _ : state) benchmark::DoNotOptimize(medmesh::MeshTopology::build(m));
  state.counters["faces"] = static_cast<double>(m.num_faces());
}
BENCHMARK(BM_TopologyBuild1M)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);
