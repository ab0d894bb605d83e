// `medmesh optimize IN OUT`: the learned cascade (core/medmesh/cascade/optimize.hpp) on a mesh or a mask
// volume (Marching Cubes or the model's mask start first; per segment for a DICOM SEG); report on
// stderr, or one JSON object with --json.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "medmesh/cascade/optimize.hpp"
#include "medmesh/error.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/topology/mesh_cleaning.hpp"
#include "medmesh/volume/label_surfaces.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace {

struct OptimizeArgs {
  std::string input, output, model, slice_direction, pipeline = "slice-aware";
  std::optional<int> stages;
  std::optional<std::int32_t> label;
  bool json = false;
};

nlohmann::json vec_json(const medmesh::Vec3& v) { return {v[0] + 0.0, v[1] + 0.0, v[2] + 0.0}; }

void run(const OptimizeArgs& args) {
  using namespace medmesh;
  const auto start = std::chrono::steady_clock::now();
  const std::filesystem::path model_path = args.model.empty() ? cascade::default_model_path() : std::filesystem::path(args.model);
  const cascade::CascadeModel model = cascade::load_model_file(model_path);
  cascade::OptimizeParams params;
  params.stages = args.stages;
  params.mask_pipeline = *cascade::parse_mask_pipeline(args.pipeline);  // checked by the option
  if (!args.slice_direction.empty()) params.slice_direction = cli::parse_direction(args.slice_direction);
  const Progress progress([](std::string_view stage, double fraction) {
    cli::print_progress(stage, fraction);
    return true;
  });

  Mesh mesh;
  cascade::OptimizeReport report;
  std::vector<std::int32_t> vertex_labels;
  nlohmann::json segments = nullptr;
  const bool mask_input = io::volume_format_from_path(args.input).has_value();
  if (mask_input) {
    const io::LabelLayers layers = io::read_volume_layers_file(args.input);
    std::vector<std::pair<std::int32_t, cascade::OptimizeReport>> reports;
    mesh = layered_surface(layers, args.label, [&](const MaskVolume& layer, std::optional<std::int32_t> label) {
      cascade::OptimizeReport r;
      Mesh m = cascade::optimize_mask(layer, {.label = label}, model, params, &r, progress);
      reports.emplace_back(label.value_or(0), r);
      return m;
    }, vertex_labels);
    // Several segments: totals over them, stage and direction details of the first.
    report = reports.front().second;  // pipeline too
    for (std::size_t i = 1; i < reports.size(); ++i) {
      const cascade::OptimizeReport& r = reports[i].second;
      report.volume_before += r.volume_before;
      report.volume_after += r.volume_after;
      report.staircase_vertices += r.staircase_vertices;
      report.surface_seconds += r.surface_seconds;
      report.detection_seconds += r.detection_seconds;
      report.seconds += r.seconds;
    }
    if (!vertex_labels.empty()) {
      segments = nlohmann::json::array();
      for (const auto& [label, r] : reports)
        segments.push_back({{"label", label}, {"faces", r.faces}, {"volume_before", r.volume_before},
                            {"volume_after", r.volume_after}});
    }
  } else {
    if (args.label) throw Error(ErrorKind::InvalidArgument, "--label applies to mask inputs only");
    mesh = io::read_mesh_file(args.input);
    clean_mesh(mesh);
    report = cascade::optimize_mesh(mesh, model, params, progress);
  }
  io::MeshWriteOptions write;
  write.comment = "medmesh optimize model=" + model.name + " " + model.checksum;
  if (io::mesh_format_from_path(args.output) == io::MeshFormat::Draco) write.vertex_labels = vertex_labels;
  io::write_mesh_file(mesh, args.output, write);
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  nlohmann::json stages = nlohmann::json::array();
  for (const auto& s : report.stages)
    stages.push_back({{"seconds", s.seconds}, {"volume_after", s.volume_after}, {"flips_prevented", s.flips_prevented}});
  const nlohmann::json j = {{"input", args.input},
                            {"output", args.output},
                            {"pipeline", cascade::to_string(report.pipeline)},
                            {"model", model.name},
                            {"model_checksum", model.checksum},
                            {"vertices", mesh.num_vertices()},
                            {"faces", mesh.num_faces()},
                            {"volume_before", report.volume_before},
                            {"volume_after", report.volume_after},
                            {"slice_direction", vec_json(report.slice_direction)},
                            {"slice_direction_estimated", report.slice_direction_estimated},
                            {"staircase_vertices", report.staircase_vertices},
                            {"surface_seconds", report.surface_seconds},
                            {"detection_seconds", report.detection_seconds},
                            {"stages", stages},
                            {"segments", segments},
                            {"optimize_seconds", report.seconds},
                            {"total_seconds", total}};
  if (args.json) {
    std::cout << j.dump() << "\n";
    return;
  }
  const double change = report.volume_before != 0.0 ? 100.0 * (report.volume_after / report.volume_before - 1.0) : 0.0;
  std::fprintf(stderr, "%s: %zu faces, volume %+.2f %%, slice direction (%.3f, %.3f, %.3f)%s, pipeline %s, model %s\n",
               args.output.c_str(), mesh.num_faces(), change, report.slice_direction[0], report.slice_direction[1],
               report.slice_direction[2], report.slice_direction_estimated ? " estimated" : "",
               cascade::to_string(report.pipeline), model.name.c_str());
  std::fprintf(stderr, "  surface %.2f s, detection %.2f s", report.surface_seconds, report.detection_seconds);
  for (std::size_t s = 0; s < report.stages.size(); ++s)
    std::fprintf(stderr, ", stage %zu %.2f s", s + 1, report.stages[s].seconds);
  std::fprintf(stderr, ", total %.2f s\n", total);
}

const medmesh::cli::CommandRegistration registration{
    "optimize", "Optimise a staircase MC mesh or a mask volume with the learned cascade",
    [](CLI::App& app) {
      auto args = std::make_shared<OptimizeArgs>();
      app.add_option("IN", args->input,
                     "mesh (ply, obj, stl, off, drc) or mask (nii, nii.gz, nrrd, seg.nrrd, DICOM SEG dcm: every "
                     "segment its own surface, numbers kept as the 'label' attribute in .drc)")
          ->required();
      app.add_option("OUT", args->output, "output mesh; format from the extension")->required();
      app.add_option("--model", args->model, "cascade model file (default: $MEDMESH_MODEL, else the shipped model)");
      app.add_option("--stages", args->stages, "run only the first N stages");
      app.add_option("--pipeline", args->pipeline,
                     "mask inputs: slice-aware (default: reconstruction between the kept slices) or cascade "
                     "(the paper's: MC, then the learned stages); mesh inputs always run the cascade")
          ->check(CLI::IsMember({"slice-aware", "cascade"}));
      app.add_option("--slice-direction", args->slice_direction, "x | y | z | X,Y,Z (default: known or estimated)");
      app.add_option("--label", args->label, "mask inputs: extract voxels with this label (DICOM SEG: segment number; default: all "
                     "non-zero, a SEG's every segment)");
      app.add_flag("--json", args->json, "print one JSON object on stdout");
      return [args] { run(*args); };
    }};

}  // namespace
