// Staircase detection (the paper's §4.1) plus the staircase-sensitive Laplacian (eq. 4–7) on a ~1M-face MC
// mesh of a thick-slice ellipsoid mask, on one thread and on all cores (tbb::global_control); the
// crease test of detection (slice_crease_detection, not in the paper) alone.
#include <benchmark/benchmark.h>

#include <cmath>
#include <thread>

#include <tbb/global_control.h>

#include "medmesh/staircase/detect_staircases.hpp"
#include "medmesh/staircase/slice_crease_detection.hpp"
#include "medmesh/staircase/staircase_laplacian.hpp"
#include "medmesh/volume/marching_cubes.hpp"

namespace {

// Wobbly ellipsoid, 0.25 mm in-plane and 1 mm slices (k = 4 staircases), about 1M faces.
const medmesh::Mesh& staircase_mesh() {
  static const medmesh::Mesh mesh = [] {
    medmesh::MaskVolume mask;
    const double dx = 0.25, dz = 1.0;
    const Eigen::Vector3d radii(66.0, 55.0, 46.0);
    mask.dims = {static_cast<std::int64_t>(2 * radii.x() / dx) + 5, static_cast<std::int64_t>(2 * radii.y() / dx) + 5,
                 static_cast<std::int64_t>(2 * radii.z() / dz) + 5};
    mask.voxel_to_world.diagonal() << dx, dx, dz, 1.0;
    mask.labels.assign(mask.num_voxels(), 0);
    for (std::int64_t k = 0; k < mask.dims[2]; ++k)
      for (std::int64_t j = 0; j < mask.dims[1]; ++j)
        for (std::int64_t i = 0; i < mask.dims[0]; ++i) {
          const Eigen::Vector3d p((i - mask.dims[0] / 2) * dx, (j - mask.dims[1] / 2) * dx,
                                  (k - mask.dims[2] / 2) * dz);
          const double r = p.cwiseQuotient(radii).norm();
          const double wobble = 0.05 * std::sin(0.15 * p.x()) * std::cos(0.12 * p.y());
          mask.labels[mask.index(i, j, k)] = r < 1.0 + wobble;
        }
    return medmesh::volume::marching_cubes(mask);
  }();
  return mesh;
}

int all_cores() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

// Median of 3 single runs on one thread and on all cores.
void one_thread_and_all_cores(benchmark::internal::Benchmark* b) {
  b->Arg(1)
      ->Arg(all_cores())
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime()
      ->Iterations(1)
      ->Repetitions(3)
      ->ReportAggregatesOnly(true);
}

void BM_StaircaseDetectAndFilter(benchmark::State& state) {
  const tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                                    static_cast<std::size_t>(state.range(0)));
  const medmesh::Mesh& mesh = staircase_mesh();
  const medmesh::MeshTopology topo = medmesh::MeshTopology::build(mesh);
  medmesh::staircase::StaircaseParams params;
  params.force_estimate = true;  // the full §4.1 path, including the Gauss-sphere estimate
  std::size_t stairs = 0;
  for (auto _ : state) {
    medmesh::Mesh smoothed = mesh;
    const auto det =
        medmesh::staircase::detect_staircases(smoothed, topo, medmesh::staircase::staircase_flags_only(params));
    medmesh::staircase::staircase_laplacian(smoothed, topo, {}, det.staircase);
    stairs = det.staircase_count();
    benchmark::DoNotOptimize(smoothed.vertices.data());
  }
  state.counters["faces"] = static_cast<double>(mesh.num_faces());
  state.counters["staircase_vertices"] = static_cast<double>(stairs);
  state.counters["threads"] = static_cast<double>(state.range(0));
}
BENCHMARK(BM_StaircaseDetectAndFilter)->Apply(one_thread_and_all_cores);

void detect_repeatedly(benchmark::State& state, const medmesh::staircase::StaircaseParams& params) {
  const tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                                    static_cast<std::size_t>(state.range(0)));
  const medmesh::Mesh& mesh = staircase_mesh();
  const medmesh::MeshTopology topo = medmesh::MeshTopology::build(mesh);
  for (auto _ : state) benchmark::DoNotOptimize(medmesh::staircase::detect_staircases(mesh, topo, params));
}

// Every label (staircase, tensor-voting features, creases), the slice direction estimated.
void BM_StaircaseDetectOnly(benchmark::State& state) {
  medmesh::staircase::StaircaseParams params;
  params.force_estimate = true;
  detect_repeatedly(state, params);
}
BENCHMARK(BM_StaircaseDetectOnly)->Apply(one_thread_and_all_cores);

// As the cascade and the staircase filter run it: the staircase flags, no crease pass.
void BM_StaircaseFlagsOnly(benchmark::State& state) {
  medmesh::staircase::StaircaseParams params;
  params.force_estimate = true;
  detect_repeatedly(state, medmesh::staircase::staircase_flags_only(params));
}
BENCHMARK(BM_StaircaseFlagsOnly)->Apply(one_thread_and_all_cores);

void BM_SliceCreases(benchmark::State& state) {
  const tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                                    static_cast<std::size_t>(state.range(0)));
  const medmesh::Mesh& mesh = staircase_mesh();
  const medmesh::MeshTopology topo = medmesh::MeshTopology::build(mesh);
  const medmesh::Positions normals = medmesh::face_normals(mesh);
  for (auto _ : state)
    benchmark::DoNotOptimize(medmesh::staircase::detect_slice_creases(mesh, topo, normals, Eigen::Vector3d::UnitZ()));
}
BENCHMARK(BM_SliceCreases)->Apply(one_thread_and_all_cores);

}  // namespace
