#include "medmesh/pipeline/optimize_input.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "medmesh/error.hpp"
#include "medmesh/reconstruction/mc_grid_recovery.hpp"
#include "medmesh/topology/decimate.hpp"
#include "medmesh/topology/mesh_cleaning.hpp"
#include "medmesh/volume/label_surfaces.hpp"

namespace medmesh::pipeline {
namespace {

struct Surfaces {
  std::vector<Mesh> meshes;
  std::vector<SurfaceSummary> summaries;
  std::optional<MeshGridSummary> mesh_grid;
};

void check_face_limit(const Mesh& surface, const InputLimits& limits) {
  if (surface.num_faces() > limits.max_faces)
    throw Error(ErrorKind::TooLarge, "the surface has " + std::to_string(surface.num_faces()) +
                                         " faces, over the limit of " + std::to_string(limits.max_faces));
}

// A Marching Cubes mesh whose mask can be recovered takes the mask's slice-aware path; any other
// mesh (or pipeline=cascade) the paper's cascade.
Surfaces optimize_mesh_input(Mesh mesh, const OptimizeJob& job, const InputLimits& limits, const Progress& progress) {
  if (job.labels.label || job.labels.all_labels)
    throw Error(ErrorKind::InvalidArgument, "labels apply to mask inputs only");
  progress.report("clean", 0.0);
  topology::clean_mesh(mesh);
  if (mesh.empty()) throw Error(ErrorKind::Unusable, "no faces left after cleaning the mesh");
  Surfaces out;
  if (job.params.mask_pipeline == cascade::MaskPipeline::SliceAware) {
    progress.report("recover grid", 0.0);
    reconstruction::GridRecovery grid =
        reconstruction::recover_marching_cubes_grid(mesh, {.max_voxels = limits.max_voxels});
    out.mesh_grid = MeshGridSummary{grid.mask.has_value(), grid.reason};
    if (grid.mask) {
      out.mesh_grid->spacing = grid.mask->spacing();
      SurfaceSummary summary;
      Mesh surface = cascade::optimize_mask(*grid.mask, {}, *job.model, job.params, &summary.report, progress);
      check_face_limit(surface, limits);
      summary.report.volume_before = signed_volume(mesh);  // the upload's, as for any mesh input
      out.meshes.push_back(std::move(surface));
      out.summaries.push_back(std::move(summary));
      return out;
    }
  }
  out.summaries.push_back({0, cascade::optimize_mesh(mesh, *job.model, job.params, progress)});
  out.meshes.push_back(std::move(mesh));
  return out;
}

Surfaces optimize_mask_input(const volume::LabelLayers& layers, const OptimizeJob& job, const InputLimits& limits,
                             const Progress& progress) {
  if (layers.layers.front().num_voxels() * layers.layers.size() > limits.max_voxels)
    throw Error(ErrorKind::TooLarge, "mask volume over the voxel limit of " + std::to_string(limits.max_voxels));
  Surfaces out;
  for (const auto& label : volume::surface_labels(layers, job.labels.label, job.labels.all_labels)) {
    SurfaceSummary summary;
    summary.label = label.value_or(0);
    Mesh mesh = cascade::optimize_mask(volume::surface_layer(layers, label), {.label = label}, *job.model, job.params,
                                       &summary.report, progress);
    check_face_limit(mesh, limits);
    out.meshes.push_back(std::move(mesh));
    out.summaries.push_back(std::move(summary));
  }
  return out;
}

// Each surface keeps its share of an absolute target, so small structures are not decimated away.
DecimationSummary decimate_surfaces(std::vector<Mesh>& meshes, const DecimateTarget& target, const Progress& progress) {
  std::size_t total = 0;
  for (const Mesh& m : meshes) total += m.num_faces();
  DecimationSummary summary;
  summary.max_error_mm = target.max_error_mm;
  for (Mesh& m : meshes) {
    const double faces = static_cast<double>(m.num_faces());
    topology::DecimateParams p;
    p.max_error_mm = target.max_error_mm;
    p.target_faces = static_cast<std::size_t>(
        std::llround(target.fraction ? *target.fraction * faces
                                     : faces / static_cast<double>(total) * double(target.faces.value_or(total))));
    p.target_faces = std::clamp<std::size_t>(p.target_faces, 4, m.num_faces());
    const topology::DecimateReport r = topology::decimate_mesh(m, p, progress);
    summary.faces_before += r.faces_before;
    summary.faces_after += r.faces_after;
    summary.reached_target = summary.reached_target && r.reached_target;
  }
  return summary;
}

}  // namespace

OptimizeOutcome optimize_input(OptimizeInput input, const OptimizeJob& job, const InputLimits& limits,
                               const Progress& progress) {
  if (!job.model) throw Error(ErrorKind::InvalidArgument, "no model given");
  Surfaces surfaces = std::holds_alternative<Mesh>(input)
                          ? optimize_mesh_input(std::move(std::get<Mesh>(input)), job, limits, progress)
                          : optimize_mask_input(std::get<volume::LabelLayers>(input), job, limits, progress);
  OptimizeOutcome out;
  OptimizeSummary& s = out.summary;
  s.model_name = job.model_name.empty() ? job.model->name : job.model_name;
  s.model_checksum = job.model->checksum;
  s.pipeline = surfaces.summaries.front().report.pipeline;
  s.mesh_grid = std::move(surfaces.mesh_grid);
  s.labels_chosen = std::holds_alternative<volume::LabelLayers>(input) &&
                    (job.labels.label || job.labels.all_labels || std::get<volume::LabelLayers>(input).per_segment);
  double surface_s = 0, detect_s = 0, cascade_s = 0;
  for (const SurfaceSummary& surface : surfaces.summaries) {
    s.volume_before += surface.report.volume_before;
    s.volume_after += surface.report.volume_after;
    surface_s += surface.report.surface_seconds;
    detect_s += surface.report.detection_seconds;
    for (const auto& stage : surface.report.stages) cascade_s += stage.seconds;
  }
  if (surface_s > 0) s.stage_seconds.emplace_back("surface", surface_s);
  s.stage_seconds.emplace_back("detect", detect_s);
  s.stage_seconds.emplace_back("cascade", cascade_s);

  if (job.decimate) {
    const auto t0 = std::chrono::steady_clock::now();
    s.decimation = decimate_surfaces(surfaces.meshes, *job.decimate, progress);
    s.stage_seconds.emplace_back("decimate",
                                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }

  s.frame = surfaces.meshes.front().frame;
  if (job.frame && *job.frame != s.frame) {
    if (s.frame == WorldFrame::Unknown)
      throw Error(ErrorKind::InvalidArgument, "the input's world frame is unknown; cannot convert it");
    for (Mesh& m : surfaces.meshes) convert_frame(m, *job.frame);
    s.frame = *job.frame;
  }

  const bool split = s.labels_chosen && !job.labels.label;  // one surface per label, labelled per vertex
  if (split) {
    std::vector<std::int32_t> labels;
    for (const SurfaceSummary& surface : surfaces.summaries) labels.push_back(surface.label);
    out.mesh = volume::merge_label_surfaces(surfaces.meshes, labels, out.vertex_labels);
  } else {
    out.mesh = std::move(surfaces.meshes.front());
  }
  if (s.decimation) s.volume_after = signed_volume(out.mesh);
  s.faces = out.mesh.num_faces();
  s.vertices = out.mesh.num_vertices();
  s.surfaces = std::move(surfaces.summaries);
  return out;
}

std::string to_string(const MeshGridSummary& grid) {
  return grid.recovered ? "recovered" : "not recovered: " + grid.reason;
}

nlohmann::json to_json(const MeshGridSummary& grid) {
  nlohmann::json spacing = nullptr;
  if (grid.recovered) spacing = {grid.spacing[0], grid.spacing[1], grid.spacing[2]};
  return {{"recovered", grid.recovered}, {"reason", grid.reason}, {"spacing_mm", spacing}};
}

std::string provenance(const OptimizeSummary& summary) {
  return std::string("medmesh ") + MEDMESH_VERSION + " model " + summary.model_name + " " + summary.model_checksum +
         " frame " + to_string(summary.frame);
}

io::MeshWriteOptions write_options(const OptimizeOutcome& outcome, io::MeshFormat format) {
  io::MeshWriteOptions options;
  options.comment = provenance(outcome.summary);
  if (format == io::MeshFormat::Draco) options.vertex_labels = outcome.vertex_labels;
  return options;
}

}  // namespace medmesh::pipeline
