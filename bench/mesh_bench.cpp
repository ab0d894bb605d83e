#include <benchmark/benchmark.h>

#include "medmesh/mesh.hpp"
#include "test_support.hpp"

// Topology build on a regular grid mesh of ~1M faces.

static void BM_TopologyBuild1M(benchmark::State& state) {
  const auto m = medmesh::test::grid_mesh(708);
  for (auto _ : state) benchmark::DoNotOptimize(medmesh::MeshTopology::build(m));
  state.counters["faces"] = static_cast<double>(m.num_faces());
}
BENCHMARK(BM_TopologyBuild1M)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);
