// `medmesh staircase IN`: staircase detection of the paper's §4.1 on a mesh or a mask (MC first); reports the
// slice direction (known or estimated), its confidence and the vertex classes; optional labelled PLY.
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "medmesh/error.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/staircase/detect_staircases.hpp"
#include "medmesh/staircase/labelled_ply.hpp"
#include "medmesh/volume/label_surfaces.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace {

struct StaircaseArgs {
  std::string input, out, slice_direction;
  bool json = false;
};

void run(const StaircaseArgs& args) {
  using namespace medmesh;
  const Progress progress([](std::string_view stage, double fraction) {
    cli::print_progress(stage, fraction);
    return true;
  });
  Mesh mesh;
  const bool is_mask = volume::volume_format_from_path(args.input).has_value();
  if (is_mask) {
    progress.report("read mask", 0.0);
    std::vector<std::int32_t> vertex_labels;  // a SEG: every segment's surface in one mesh
    mesh = volume::layered_surface(
        volume::read_volume_layers_file(args.input), std::nullopt,
        [](const MaskVolume& layer, std::optional<std::int32_t> label) {
          volume::MarchingCubesParams p;
          p.label = label;
          return volume::marching_cubes(layer, p);  // carries the mask's slice axis
        },
        vertex_labels);
    progress.report("read mask", 1.0);
  } else {
    mesh = io::read_mesh_file(args.input);
  }
  staircase::StaircaseParams params;
  if (args.slice_direction == "auto")
    params.force_estimate = true;
  else if (!args.slice_direction.empty())
    params.slice_direction = medmesh::cli::parse_direction(args.slice_direction);
  const MeshTopology topo = MeshTopology::build(mesh);
  const auto det = staircase::detect_staircases(mesh, topo, params, progress);
  if (!args.out.empty()) staircase::write_labelled_ply(mesh, det, args.out);

  const Vec3& d = det.slice_direction;
  std::size_t real = 0;
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) real += det.label(v) == staircase::VertexLabel::RealFeature;
  nlohmann::json j = {{"input", args.input},
                      {"vertices", mesh.num_vertices()},
                      {"faces", mesh.num_faces()},
                      {"slice_direction", {d[0] + 0.0, d[1] + 0.0, d[2] + 0.0}},
                      {"estimated", det.estimated},
                      {"confidence", det.confidence},
                      {"face_vertices", det.count(staircase::VertexClass::Face)},
                      {"edge_vertices", det.count(staircase::VertexClass::Edge)},
                      {"corner_vertices", det.count(staircase::VertexClass::Corner)},
                      {"staircase_vertices", det.staircase_count()},
                      {"crease_vertices", det.crease_count()},
                      {"real_feature_vertices", real}};
  if (det.estimated)
    j["estimate"] = {{"feature_faces", det.estimate.feature_faces},
                     {"candidates", det.estimate.candidates},
                     {"perpendicular_faces", det.estimate.perpendicular_faces},
                     {"runner_up_faces", det.estimate.runner_up_faces}};
  if (!args.out.empty()) j["labelled_ply"] = args.out;
  if (args.json) {
    std::cout << j.dump() << "\n";
    return;
  }
  std::cout << "slice direction   " << d[0] + 0.0 << " " << d[1] + 0.0 << " " << d[2] + 0.0
            << (det.estimated ? " (estimated, confidence " + std::to_string(det.confidence) + ")" : " (known)") << "\n"
            << "vertices          " << mesh.num_vertices() << ": " << j["face_vertices"] << " face, "
            << j["edge_vertices"] << " edge, " << j["corner_vertices"] << " corner\n"
            << "staircase         " << det.staircase_count() << " vertices, real features " << real << " ("
            << det.crease_count() << " on creases across the slices)\n";
  if (!args.out.empty()) std::cout << "labelled PLY      " << args.out << " (red staircase, blue real feature)\n";
}

const medmesh::cli::CommandRegistration staircase_command{
    "staircase", "Detect staircase vertices and the slice direction of a mesh or mask (the paper, section 4.1)",
    [](CLI::App& app) {
      auto args = std::make_shared<StaircaseArgs>();
      app.add_option("IN", args->input, "mesh file, or a NIfTI/NRRD/DICOM SEG mask (Marching Cubes first)")
          ->required()
          ->check(CLI::ExistingFile);
      app.add_option("--slice-direction", args->slice_direction,
                     "x, y, z (world axes), X,Y,Z, or auto (always estimate); default: a mask's own axis, "
                     "estimated for meshes");
      app.add_flag("--json", args->json, "print one JSON object on stdout");
      app.add_option("--out", args->out, "write a binary PLY with per-vertex colours and labels");
      return [args] { run(*args); };
    }};

}  // namespace
