// Marching Cubes on CT-sized masks (256^3 sphere, 512x512x128 blob), shape-based interpolation of
// a 5 mm-sliced mask, and the grid recovery of the blob's MC mesh (the cost a mesh upload pays for
// the slice-aware path; compare with the blob's MC above), and the default pipeline on a
// liver-sized mask (512x512x60, 0.6 mm pixels, 5 mm slices) to Draco; medians of 3 repetitions.
// peak_rss_mb is the process's peak so far: run that benchmark alone (--benchmark_filter=Liver).
#include <benchmark/benchmark.h>

#include <sys/resource.h>

#include <cmath>
#include <cstdlib>

#include "medmesh/cascade/cascade_model.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/pipeline/optimize_input.hpp"
#include "medmesh/reconstruction/mc_grid_recovery.hpp"
#include "medmesh/reconstruction/slice_aware_surface.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/shape_interpolation.hpp"
#include "medmesh/volume/slice_stack.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace {

// Sphere of radius 0.4 * extent, or (blob) the same sphere with a smooth radial ripple.
medmesh::MaskVolume make_mask(std::array<std::int64_t, 3> dims, const Eigen::Vector3d& spacing, bool blob) {
  medmesh::MaskVolume v;
  v.dims = dims;
  v.voxel_to_world.topLeftCorner<3, 3>() = spacing.asDiagonal();
  v.frame = medmesh::WorldFrame::RAS;
  v.labels.assign(v.num_voxels(), 0);
  const Eigen::Vector3d extent(dims[0] * spacing[0], dims[1] * spacing[1], dims[2] * spacing[2]);
  const Eigen::Vector3d c = extent / 2;
  const double r = 0.4 * extent.minCoeff();
  for (std::int64_t k = 0; k < dims[2]; ++k)
    for (std::int64_t j = 0; j < dims[1]; ++j)
      for (std::int64_t i = 0; i < dims[0]; ++i) {
        const Eigen::Vector3d p = Eigen::Vector3d(i * spacing[0], j * spacing[1], k * spacing[2]) - c;
        const Eigen::Vector3d q = p.cwiseQuotient(extent / extent.minCoeff());  // ellipsoid across the box
        const double rr = blob ? r * (1 + 0.15 * std::sin(3 * std::atan2(q[1], q[0])) * std::cos(2 * q[2] / r)) : r;
        if (q.norm() < rr) v.labels[v.index(i, j, k)] = 1;
      }
  return v;
}

const medmesh::MaskVolume& sphere256() {
  static const medmesh::MaskVolume v = make_mask({256, 256, 256}, Eigen::Vector3d(1, 1, 1), false);
  return v;
}
const medmesh::MaskVolume& blob512() {
  static const medmesh::MaskVolume v = make_mask({512, 512, 128}, Eigen::Vector3d(0.7, 0.7, 2.5), true);
  return v;
}

void BM_MarchingCubesSphere256(benchmark::State& state) {
  const auto& v = sphere256();
  std::size_t faces = 0;
  for (auto _ : state) faces = medmesh::volume::marching_cubes(v).num_faces();
  state.counters["faces"] = static_cast<double>(faces);
}
BENCHMARK(BM_MarchingCubesSphere256)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

void BM_MarchingCubesBlob512x512x128(benchmark::State& state) {
  const auto& v = blob512();
  std::size_t faces = 0;
  for (auto _ : state) faces = medmesh::volume::marching_cubes(v).num_faces();
  state.counters["faces"] = static_cast<double>(faces);
}
BENCHMARK(BM_MarchingCubesBlob512x512x128)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

// Marching Cubes of the mask file named by $MEDMESH_BENCH_MASK (bench/mc_vs_vtk.sh runs it beside
// VTK's discrete flying edges on the same file); skipped without it.
void BM_MarchingCubesOfMaskFile(benchmark::State& state) {
  const char* path = std::getenv("MEDMESH_BENCH_MASK");
  if (!path) return state.SkipWithError("MEDMESH_BENCH_MASK is not set");
  const medmesh::MaskVolume v = medmesh::volume::read_volume_file(path);
  std::size_t faces = 0;
  for (auto _ : state) faces = medmesh::volume::marching_cubes(v).num_faces();
  state.counters["faces"] = static_cast<double>(faces);
}
BENCHMARK(BM_MarchingCubesOfMaskFile)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

void BM_RecoverGridOfBlob512x512x128Mesh(benchmark::State& state) {
  static const medmesh::Mesh mesh = medmesh::volume::marching_cubes(blob512());
  bool recovered = false;
  for (auto _ : state) recovered = medmesh::reconstruction::recover_marching_cubes_grid(mesh).mask.has_value();
  if (!recovered) state.SkipWithError("grid not recovered");
  state.counters["faces"] = static_cast<double>(mesh.num_faces());
}
BENCHMARK(BM_RecoverGridOfBlob512x512x128Mesh)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

void BM_DefaultPipelineLiverSizedMaskToDraco(benchmark::State& state) {
  static const medmesh::MaskVolume v = make_mask({512, 512, 60}, Eigen::Vector3d(0.6, 0.6, 5.0), true);
  static const medmesh::cascade::CascadeModel model =
      medmesh::cascade::load_model_file(medmesh::cascade::default_model_path());
  medmesh::pipeline::OptimizeJob job;
  job.model = &model;
  std::size_t faces = 0, bytes = 0;
  for (auto _ : state) {
    medmesh::volume::LabelLayers layers;
    layers.layers.push_back(v);
    const auto out = medmesh::pipeline::optimize_input(std::move(layers), job, {});
    bytes = medmesh::io::write_mesh(out.mesh, medmesh::io::MeshFormat::Draco).size();
    faces = out.mesh.num_faces();
  }
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  state.counters["faces"] = static_cast<double>(faces);
  state.counters["draco_kb"] = static_cast<double>(bytes) / 1024.0;
  state.counters["mc_faces"] = static_cast<double>(medmesh::volume::marching_cubes(v).num_faces());
  state.counters["peak_rss_mb"] = static_cast<double>(usage.ru_maxrss) / 1024.0;
}
BENCHMARK(BM_DefaultPipelineLiverSizedMaskToDraco)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

// The slice-aware pipeline's constrained implicit alone (its band, data term and fine grid, the
// field without the prior) on the 512x512x128 blob; argument 1: AVX2 where the CPU has it, 0: the
// baseline code (the same bits). The field's copy back to the start is not timed.
void BM_ConstrainedImplicitSolveBlob512x512x128(benchmark::State& state) {
  const medmesh::reconstruction::SliceAwareParams defaults;
  medmesh::volume::ShapeInterpolationParams interpolation = defaults.interpolation;
  const double pixel_mm = medmesh::reconstruction::in_plane_spacing(blob512());
  interpolation.target_spacing_mm = defaults.axial_step_pixels * pixel_mm;
  static const medmesh::volume::SliceStack stack(blob512(), interpolation);
  static const medmesh::volume::SampleField start = stack.field();
  const medmesh::volume::KeptPlanes kept{stack.slice_axis(), stack.steps_per_slice(), stack.steps_per_slice(),
                                         stack.kept_slices()};
  medmesh::volume::ConstrainedImplicitParams params = *defaults.implicit;
  params.vector_units = state.range(0) != 0;
  medmesh::volume::SampleField field;
  medmesh::volume::ConstrainedImplicitReport report;
  for (auto _ : state) {
    state.PauseTiming();
    field = start;
    state.ResumeTiming();
    report = medmesh::volume::solve_constrained_implicit(field, stack.geometry(), kept, pixel_mm, params);
  }
  state.counters["band_samples"] = static_cast<double>(report.free_samples);
  state.counters["iterations"] = report.iterations;
}
BENCHMARK(BM_ConstrainedImplicitSolveBlob512x512x128)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

void BM_ShapeInterpolation256x256x40(benchmark::State& state) {
  static const medmesh::MaskVolume v = make_mask({256, 256, 40}, Eigen::Vector3d(0.8, 0.8, 5.0), true);
  std::size_t faces = 0;
  for (auto _ : state) faces = medmesh::volume::shape_interpolated_surface(v).num_faces();
  state.counters["faces"] = static_cast<double>(faces);
}
BENCHMARK(BM_ShapeInterpolation256x256x40)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

}  // namespace
