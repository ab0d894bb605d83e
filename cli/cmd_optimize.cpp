// `medmesh optimize IN OUT`: the learned cascade (core/medmesh/cascade/optimize.hpp) on a mesh or a mask
// volume (Marching Cubes or the model's mask start first); report on stderr, or one JSON object with --json.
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
#include "medmesh/volume/volume_io.hpp"

namespace {

struct OptimizeArgs {
  std::string input, output, model, slice_direction;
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
  if (!args.slice_direction.empty()) params.slice_direction = cli::parse_direction(args.slice_direction);
  const Progress progress([](std::string_view stage, double fraction) {
    cli::print_progress(stage, fraction);
    return true;
  });

  Mesh mesh;
  cascade::OptimizeReport report;
  const bool mask_input = io::volume_format_from_path(args.input).has_value();
  if (mask_input) {
    const MaskVolume volume = io::read_volume_file(args.input);
    mesh = cascade::optimize_mask(volume, {.label = args.label}, model, params, &report, progress);
  } else {
    if (args.label) throw Error(ErrorKind::InvalidArgument, "--label applies to mask inputs only");
    mesh = io::read_mesh_file(args.input);
    clean_mesh(mesh);
    report = cascade::optimize_mesh(mesh, model, params, progress);
  }
  io::MeshWriteOptions write;
  write.comment = "medmesh optimize model=" + model.name + " " + model.checksum;
  io::write_mesh_file(mesh, args.output, write);
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  nlohmann::json stages = nlohmann::json::array();
  for (const auto& s : report.stages)
    stages.push_back({{"seconds", s.seconds}, {"volume_after", s.volume_after}, {"flips_prevented", s.flips_prevented}});
  const nlohmann::json j = {{"input", args.input},
                            {"output", args.output},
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
                            {"optimize_seconds", report.seconds},
                            {"total_seconds", total}};
  if (args.json) {
    std::cout << j.dump() << "\n";
    return;
  }
  const double change = report.volume_before != 0.0 ? 100.0 * (report.volume_after / report.volume_before - 1.0) : 0.0;
  std::fprintf(stderr, "%s: %zu faces, volume %+.2f %%, slice direction (%.3f, %.3f, %.3f)%s, model %s\n",
               args.output.c_str(), mesh.num_faces(), change, report.slice_direction[0], report.slice_direction[1],
               report.slice_direction[2], report.slice_direction_estimated ? " estimated" : "", model.name.c_str());
  std::fprintf(stderr, "  surface %.2f s, detection %.2f s", report.surface_seconds, report.detection_seconds);
  for (std::size_t s = 0; s < report.stages.size(); ++s)
    std::fprintf(stderr, ", stage %zu %.2f s", s + 1, report.stages[s].seconds);
  std::fprintf(stderr, ", total %.2f s\n", total);
}

const medmesh::cli::CommandRegistration registration{
    "optimize", "Optimise a staircase MC mesh or a mask volume with the learned cascade",
    [](CLI::App& app) {
      auto args = std::make_shared<OptimizeArgs>();
      app.add_option("IN", args->input, "mesh (ply, obj, stl, off, drc) or mask (nii, nii.gz, nrrd, seg.nrrd)")
          ->required();
      app.add_option("OUT", args->output, "output mesh; format from the extension")->required();
      app.add_option("--model", args->model, "cascade model file (default: $MEDMESH_MODEL, else the shipped model)");
      app.add_option("--stages", args->stages, "run only the first N stages");
      app.add_option("--slice-direction", args->slice_direction, "x | y | z | X,Y,Z (default: known or estimated)");
      app.add_option("--label", args->label, "mask inputs: extract voxels with this label (default: all non-zero)");
      app.add_flag("--json", args->json, "print one JSON object on stdout");
      return [args] { run(*args); };
    }};

}  // namespace
