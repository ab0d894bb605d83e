// The full default cascade (models/default.mmodel.json or $MEDMESH_MODEL) on a ~1M-face staircase MC
// mesh, one thread and all cores, beside the windowed-sinc filter on the same mesh (issue 4 runtime).
#include <benchmark/benchmark.h>

#include <tbb/global_control.h>
#include <tbb/info.h>

#include "medmesh/cascade/optimize.hpp"
#include "medmesh/cascade/ufnd_descriptor.hpp"
#include "medmesh/smoothing/smoothing_registry.hpp"
#include "medmesh/volume/marching_cubes.hpp"

namespace {

using namespace medmesh;

// MC of an ellipsoid (radii 120, 105, 117 mm) sampled at 0.5 × 0.5 × 2 mm: ~1M faces, staircases along z.
const Mesh& staircase_mesh() {
  static const Mesh mesh = [] {
    MaskVolume v;
    v.dims = {500, 500, 126};
    v.voxel_to_world.diagonal() << 0.5, 0.5, 2.0, 1.0;
    v.labels.assign(v.num_voxels(), 0);
    for (std::int64_t k = 0; k < v.dims[2]; ++k)
      for (std::int64_t j = 0; j < v.dims[1]; ++j)
        for (std::int64_t i = 0; i < v.dims[0]; ++i) {
          const double x = (i - 250) * 0.5 / 120.0, y = (j - 250) * 0.5 / 105.0, z = (k - 63) * 2.0 / 117.0;
          v.labels[v.index(i, j, k)] = x * x + y * y + z * z < 1.0;
        }
    return volume::marching_cubes(v);
  }();
  return mesh;
}

const cascade::CascadeModel* default_model() {
  static const auto model = []() -> std::optional<cascade::CascadeModel> {
    try {
      return cascade::load_model_file(cascade::default_model_path());
    } catch (const Error&) {
      return std::nullopt;
    }
  }();
  return model ? &*model : nullptr;
}

int threads_of(const benchmark::State& state) {
  return state.range(0) == 0 ? tbb::info::default_concurrency() : static_cast<int>(state.range(0));
}

void BM_DefaultCascade(benchmark::State& state) {
  const auto* model = default_model();
  if (!model) return state.SkipWithError("no default model (models/default.mmodel.json or $MEDMESH_MODEL)");
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads_of(state));
  for (auto _ : state) {
    state.PauseTiming();
    Mesh mesh = staircase_mesh();
    state.ResumeTiming();
    cascade::optimize_mesh(mesh, *model);
    benchmark::DoNotOptimize(mesh.vertices.data());
  }
  state.counters["faces"] = static_cast<double>(staircase_mesh().num_faces());
  state.counters["stages"] = static_cast<double>(model->stages.size());
}

void BM_WindowedSincSameMesh(benchmark::State& state) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads_of(state));
  for (auto _ : state) {
    state.PauseTiming();
    Mesh mesh = staircase_mesh();
    state.ResumeTiming();
    smoothing::apply_filter(mesh, "windowed-sinc");
    benchmark::DoNotOptimize(mesh.vertices.data());
  }
  state.counters["faces"] = static_cast<double>(staircase_mesh().num_faces());
}

// The cascade's descriptor alone (eight unilateral filters and the frames) on the same mesh.
void BM_UfndDescriptors(benchmark::State& state) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads_of(state));
  const Mesh& mesh = staircase_mesh();
  const MeshTopology topo = MeshTopology::build(mesh);
  const Positions normals = face_normals(mesh);
  for (auto _ : state)
    benchmark::DoNotOptimize(cascade::ufnd_descriptors(mesh, topo, normals, {}, Vec3::UnitZ()).features.data());
  state.counters["faces"] = static_cast<double>(mesh.num_faces());
}

// Arg 1: one thread, 0: all cores; one run each, medians of 3.
void all_cores_and_one(benchmark::internal::Benchmark* b) {
  b->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true);
  b->UseRealTime();
}

BENCHMARK(BM_DefaultCascade)->Apply(all_cores_and_one);
BENCHMARK(BM_WindowedSincSameMesh)->Apply(all_cores_and_one);
BENCHMARK(BM_UfndDescriptors)->Apply(all_cores_and_one);

}  // namespace
