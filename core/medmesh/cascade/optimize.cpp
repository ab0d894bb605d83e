#include "medmesh/cascade/optimize.hpp"

#include "medmesh/error.hpp"
#include "medmesh/filters/filter_progress.hpp"
#include "medmesh/filters/flip_guard.hpp"
#include "medmesh/filters/volume_restore.hpp"
#include "medmesh/reconstruction/slice_aware_surface.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/shape_interpolation.hpp"

namespace medmesh::cascade {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

}  // namespace

const char* to_string(MaskPipeline pipeline) noexcept {
  return pipeline == MaskPipeline::SliceAware ? "slice-aware" : "cascade";
}

std::optional<MaskPipeline> parse_mask_pipeline(const std::string& name) {
  if (name == "slice-aware") return MaskPipeline::SliceAware;
  if (name == "cascade") return MaskPipeline::Cascade;
  return std::nullopt;
}

Positions regressed_normals(const Mesh& mesh, const MeshTopology& topo, const regression::NormalRegressor& stage,
                            const UfndParams& descriptor, const Vec3& slice_direction, const Progress& progress) {
  const Positions input = face_normals(mesh);
  const UfndInputs inputs(mesh, topo, input, descriptor, slice_direction, filters::sub_progress(progress, 0.0, 0.8));
  // Descriptors and regression block by block: the whole faces × dims matrix and its frames (139 MB
  // for 1M faces) were fresh pages on every call, and the kernel's zeroing of them 8 % of the
  // cascade (perf). A block's arrays stay under medmeshd's 4 MiB mmap threshold, so malloc reuses them.
  constexpr std::size_t kBlockFaces = 16384;
  const std::size_t faces = mesh.num_faces();
  Positions out(input.rows(), 3);
  UfndDescriptors block;
  for (std::size_t first = 0; first < faces; first += kBlockFaces) {
    const std::size_t count = std::min(kBlockFaces, faces - first);
    inputs.describe(first, count, block);
    const double from = 0.8 + 0.2 * static_cast<double>(first) / static_cast<double>(faces);
    const double to = 0.8 + 0.2 * static_cast<double>(first + count) / static_cast<double>(faces);
    out.middleRows(static_cast<Eigen::Index>(first), static_cast<Eigen::Index>(count)) =
        from_frame(block.frames, regression::predict(stage, block.features, filters::sub_progress(progress, from, to)));
  }
  for (Eigen::Index f = 0; f < out.rows(); ++f) {
    const double len = out.row(f).norm();
    // A vanished network output keeps the facet's input normal (docs/algorithms.md, "Cascade guards").
    out.row(f) = len > 1e-9 ? Vec3(out.row(f) / len) : Vec3(input.row(f));
  }
  return out;
}

filters::VertexUpdateReport update_to_regressed_normals(Mesh& mesh, const MeshTopology& topo,
                                                        const regression::NormalRegressor& stage,
                                                        const CascadeSettings& settings, const Vec3& slice_direction,
                                                        const Positions& orientation_guard, const Progress& progress) {
  const Positions targets = regressed_normals(mesh, topo, stage, settings.descriptor, slice_direction,
                                              filters::sub_progress(progress, 0.0, 0.5));
  return filters::vertex_update(mesh, topo, targets, settings.vertex_update, filters::sub_progress(progress, 0.5, 1.0),
                                "vertex update", &orientation_guard);
}

OptimizeReport optimize_mesh(Mesh& mesh, const CascadeModel& model, const OptimizeParams& params,
                             const Progress& progress) {
  const auto start = Clock::now();
  if (mesh.empty()) throw Error(ErrorKind::Unusable, "the mesh has no faces");
  const int available = static_cast<int>(model.stages.size());
  const int stages = params.stages.value_or(available);
  if (stages < 0 || stages > available)
    throw Error(ErrorKind::InvalidArgument, "stages must lie in [0, " + std::to_string(available) + "] for model '" +
                                                model.name + "', got " + std::to_string(stages));
  const CascadeSettings& settings = model.settings;
  OptimizeReport report;
  report.vertices = mesh.num_vertices();
  report.faces = mesh.num_faces();
  report.volume_before = signed_volume(mesh);

  const double detection_share = 1.0 / (1.0 + 3.0 * stages);
  // Cancellation points around the topology: with the cleaning before it and detection's first
  // sweep after it, this was the longest stretch without one (10 s for 241k faces under TSan).
  progress.report("topology", 0.0);
  const MeshTopology topo = MeshTopology::build(mesh);
  progress.report("topology", 0.0);
  const Positions input_normals = face_normals(mesh);  // no stage may turn a face against these
  staircase::StaircaseParams detection_params = staircase::staircase_flags_only(settings.detection);
  if (params.slice_direction) detection_params.slice_direction = params.slice_direction;
  const auto detection_start = Clock::now();
  const staircase::StaircaseDetection detection =
      staircase::detect_staircases(mesh, topo, detection_params, filters::sub_progress(progress, 0.0, detection_share));
  report.detection_seconds = seconds_since(detection_start);
  report.slice_direction = detection.slice_direction;
  report.slice_direction_estimated = detection.estimated;
  report.staircase_vertices = detection.staircase_count();
  staircase::StaircaseLaplacianParams laplacian = settings.laplacian;
  laplacian.slice_direction = detection.slice_direction;  // the voxel-frame cotangents use it

  for (int s = 0; s < stages; ++s) {
    const auto stage_start = Clock::now();
    const Positions before = mesh.vertices;
    const double from = detection_share + (1.0 - detection_share) * s / stages;
    const double span = (1.0 - detection_share) / stages;
    if (s == 0 || settings.laplacian_every_stage)
      staircase::staircase_laplacian(mesh, topo, laplacian, detection.staircase,
                                     filters::sub_progress(progress, from, from + span / 3));
    const auto update = update_to_regressed_normals(mesh, topo, model.stages[static_cast<std::size_t>(s)], settings,
                                                    detection.slice_direction, input_normals,
                                                    filters::sub_progress(progress, from + span / 3, from + span));
    const std::size_t reverted = filters::revert_flipped_faces(before, mesh.faces, input_normals, mesh.vertices);
    report.stages.push_back({seconds_since(stage_start), signed_volume(mesh), update.flips_prevented, reverted});
  }
  if (settings.restore_volume && stages > 0) {
    const Positions before = mesh.vertices;
    report.volume_offset_mm = filters::restore_volume(mesh, topo, params.target_volume.value_or(report.volume_before));
    filters::revert_flipped_faces(before, mesh.faces, input_normals, mesh.vertices);
  }
  report.volume_after = signed_volume(mesh);
  report.seconds = seconds_since(start);
  progress.report("done", 1.0);
  return report;
}

Mesh optimize_mask(const MaskVolume& volume, const MaskSurfaceParams& surface, const CascadeModel& model,
                   const OptimizeParams& params, OptimizeReport* report, const Progress& progress) {
  const auto start = Clock::now();
  std::size_t inside = 0;
  for (const auto label : volume.labels) inside += surface.label ? label == *surface.label : label != 0;
  const double voxel_volume = std::abs(volume.voxel_to_world.topLeftCorner<3, 3>().determinant());
  const double target_volume = params.target_volume.value_or(static_cast<double>(inside) * voxel_volume);
  if (params.mask_pipeline == MaskPipeline::SliceAware) {
    reconstruction::SliceAwareParams reconstruction;
    reconstruction.interpolation.label = surface.label;
    reconstruction.interpolation.prior = model.slice_prior;
    MeshTopology rings;
    Mesh mesh =
        reconstruction::slice_aware_surface(volume, reconstruction, filters::sub_progress(progress, 0.0, 0.95), &rings);
    if (params.slice_direction) mesh.slice_direction = params.slice_direction->normalized();
    OptimizeReport r;
    r.pipeline = MaskPipeline::SliceAware;
    r.slice_prior = model.slice_prior != nullptr;
    r.vertices = mesh.num_vertices();
    r.faces = mesh.num_faces();
    r.volume_before = signed_volume(mesh);
    r.slice_direction = mesh.slice_direction.value_or(volume.slice_direction());
    r.surface_seconds = seconds_since(start);
    const Positions before = mesh.vertices;
    const Positions input_normals = face_normals(mesh);
    r.volume_offset_mm = filters::restore_volume(mesh, rings, target_volume);
    filters::revert_flipped_faces(before, mesh.faces, input_normals, mesh.vertices);
    r.volume_after = signed_volume(mesh);
    r.seconds = seconds_since(start);
    progress.report("done", 1.0);
    if (report) *report = std::move(r);
    return mesh;
  }
  Mesh mesh;
  if (model.settings.mask_start == MaskStart::ShapeInterpolation) {
    volume::ShapeInterpolationParams interpolation;
    interpolation.label = surface.label;
    mesh = volume::shape_interpolated_surface(volume, interpolation);
  } else {
    volume::MarchingCubesParams mc;
    mc.label = surface.label;
    mesh = volume::marching_cubes(volume, mc);
  }
  if (params.slice_direction) mesh.slice_direction = params.slice_direction->normalized();
  const double surface_seconds = seconds_since(start);
  OptimizeParams with_volume = params;
  with_volume.target_volume = target_volume;
  OptimizeReport r = optimize_mesh(mesh, model, with_volume, progress);
  r.surface_seconds = surface_seconds;
  r.seconds += surface_seconds;
  if (report) *report = std::move(r);
  return mesh;
}

}  // namespace medmesh::cascade
