// `medmesh optimize IN OUT`: core's optimisation use case (core/medmesh/pipeline/optimize_input.hpp)
// on a mesh or a mask volume (per segment for a DICOM SEG); report on stderr, or one JSON object
// with --json (optimize_summary.hpp).
#include <chrono>
#include <iostream>
#include <optional>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/pipeline/optimize_input.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "optimize_summary.hpp"

namespace {

struct OptimizeArgs {
  std::string input, output, model, slice_direction, pipeline = "slice-aware";
  std::optional<int> stages;
  std::optional<std::int32_t> label;
  bool json = false;
};

void run(const OptimizeArgs& args) {
  using namespace medmesh;
  const auto start = std::chrono::steady_clock::now();
  const cascade::CascadeModel model =
      cascade::load_model_file(args.model.empty() ? cascade::default_model_path() : std::filesystem::path(args.model));
  pipeline::OptimizeJob job;
  job.model = &model;
  job.params.stages = args.stages;
  job.params.mask_pipeline = *cascade::parse_mask_pipeline(args.pipeline);  // checked by the option
  if (!args.slice_direction.empty()) job.params.slice_direction = cli::parse_direction(args.slice_direction);
  job.labels.label = args.label;
  const Progress progress([](std::string_view stage, double fraction) {
    cli::print_progress(stage, fraction);
    return true;
  });
  pipeline::OptimizeInput input = volume::volume_format_from_path(args.input)
                                      ? pipeline::OptimizeInput(volume::read_volume_layers_file(args.input))
                                      : pipeline::OptimizeInput(io::read_mesh_file(args.input));
  const pipeline::OptimizeOutcome out = pipeline::optimize_input(std::move(input), job, InputLimits{}, progress);
  io::write_mesh_file(
      out.mesh, args.output,
      pipeline::write_options(out, io::mesh_format_from_path(args.output).value_or(io::MeshFormat::Ply)));
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (args.json) {
    nlohmann::json j = cli::optimize_summary_json(out.summary);
    j["input"] = args.input;
    j["output"] = args.output;
    j["total_seconds"] = total;
    std::cout << j.dump() << "\n";
    return;
  }
  cli::print_optimize_summary(args.output, out.summary, total);
}

const medmesh::cli::CommandRegistration optimize_command{
    "optimize", "Optimise a staircase MC mesh or a mask volume with the learned cascade", [](CLI::App& app) {
      auto args = std::make_shared<OptimizeArgs>();
      app.add_option("IN", args->input,
                     "mesh (ply, obj, stl, off, drc) or mask (nii, nii.gz, nrrd, seg.nrrd, DICOM SEG dcm: every "
                     "segment its own surface, numbers kept as the 'label' attribute in .drc)")
          ->required();
      app.add_option("OUT", args->output, "output mesh; format from the extension")->required();
      app.add_option("--model", args->model, "cascade model file (default: $MEDMESH_MODEL, else the shipped model)");
      app.add_option("--stages", args->stages, "run only the first N stages");
      app.add_option("--pipeline", args->pipeline,
                     "slice-aware (default: reconstruction between the kept slices, for masks and for Marching "
                     "Cubes meshes whose grid is recovered; other meshes run the cascade) or cascade (the paper's: "
                     "MC, then the learned stages)")
          ->check(CLI::IsMember({"slice-aware", "cascade"}));
      app.add_option("--slice-direction", args->slice_direction, "x | y | z | X,Y,Z (default: known or estimated)");
      app.add_option("--label", args->label,
                     "mask inputs: extract voxels with this label (DICOM SEG: segment number; default: all "
                     "non-zero, a SEG's every segment)");
      app.add_flag("--json", args->json, "print one JSON object on stdout");
      return [args] { run(*args); };
    }};

}  // namespace
