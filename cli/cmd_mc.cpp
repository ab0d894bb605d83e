// `medmesh mc MASK OUT`: NIfTI/NRRD/DICOM SEG mask -> Marching Cubes (or shape-based interpolation
// + MC; per segment for a SEG) -> optional comparison filter -> mesh file whose metadata states its
// frame and slice direction.
#include <chrono>
#include <cmath>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "medmesh/error.hpp"
#include "medmesh/filters/displacement_clamp.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/reconstruction/slice_aware_surface.hpp"
#include "medmesh/smoothing/smoothing_registry.hpp"
#include "medmesh/volume/constrained_implicit.hpp"
#include "medmesh/volume/label_surfaces.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/shape_interpolation.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace {

struct McArgs {
  std::string input, output;
  std::optional<std::int32_t> label;
  bool all = false;
  std::string interpolate = "none";
  std::optional<double> interp_spacing;
  double clamp_slices = 1.0;
  bool dome_caps = false;
  bool consistency_clamp = false;
  double clamp_pixels = medmesh::reconstruction::SliceAwareParams{}.clamp_in_plane_pixels;
  std::string smooth;
  std::string frame;
  std::string slice_direction;
  int draco_bits = 16;
  bool json = false;
};

// Adding 0.0 turns -0 (from RAS<->LPS negation) into 0.
std::string vec_text(const medmesh::Vec3& v) {
  std::ostringstream s;
  s << v[0] + 0.0 << "," << v[1] + 0.0 << "," << v[2] + 0.0;
  return s.str();
}

void run(const McArgs& args) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  medmesh::cli::print_progress("read", 0.0);
  const medmesh::volume::LabelLayers layers = medmesh::volume::read_volume_layers_file(args.input);
  const medmesh::MaskVolume& volume = layers.layers.front();
  medmesh::cli::print_progress("read", 1.0);

  std::optional<medmesh::Vec3> direction;
  if (!args.slice_direction.empty()) direction = medmesh::cli::parse_direction(args.slice_direction);
  medmesh::cli::print_progress("surface", 0.0);
  std::vector<std::int32_t> vertex_labels;
  medmesh::Mesh mesh = medmesh::volume::layered_surface(
      layers, args.label,
      [&](const medmesh::MaskVolume& layer, std::optional<std::int32_t> label) {
        if (args.interpolate == "slice-aware") {
          medmesh::reconstruction::SliceAwareParams p;
          p.interpolation.label = label;
          p.interpolation.target_spacing_mm = args.interp_spacing;
          p.clamp_in_plane_pixels = args.clamp_pixels;
          medmesh::Mesh m = medmesh::reconstruction::slice_aware_surface(layer, p);
          if (direction) m.slice_direction = direction;
          return m;
        }
        if (args.interpolate == "implicit") {
          medmesh::volume::ShapeInterpolationParams p = medmesh::reconstruction::SliceAwareParams{}.interpolation;
          p.label = label;
          p.target_spacing_mm = args.interp_spacing;
          medmesh::Mesh m = medmesh::volume::constrained_implicit_surface(layer, p);
          if (direction) m.slice_direction = direction;
          return m;
        }
        if (args.interpolate != "none") {
          medmesh::volume::ShapeInterpolationParams p;
          p.label = label;
          p.target_spacing_mm = args.interp_spacing;
          p.interpolation = args.interpolate == "pchip"         ? medmesh::volume::SliceInterpolation::Pchip
                            : args.interpolate == "catmull-rom" ? medmesh::volume::SliceInterpolation::CatmullRom
                            : args.interpolate == "spline"      ? medmesh::volume::SliceInterpolation::NaturalSpline
                                                                : medmesh::volume::SliceInterpolation::Linear;
          p.clamp_slices = args.clamp_slices;
          p.dome_caps = args.dome_caps;
          medmesh::Mesh m = medmesh::volume::shape_interpolated_surface(layer, p);
          if (direction) m.slice_direction = direction;
          return m;
        }
        medmesh::volume::MarchingCubesParams p;
        p.label = label;
        p.slice_direction = direction;
        return medmesh::volume::marching_cubes(layer, p);
      },
      vertex_labels);
  medmesh::cli::print_progress("surface", 1.0);
  const medmesh::Positions unsmoothed = mesh.vertices;
  if (!args.smooth.empty())
    medmesh::smoothing::apply_filter(mesh, args.smooth, {}, medmesh::Progress([](std::string_view stage, double f) {
                                       medmesh::cli::print_progress(stage, f);
                                       return true;
                                     }));
  if (args.consistency_clamp) {
    const double in_plane = medmesh::reconstruction::in_plane_spacing(volume);
    medmesh::filters::clamp_displacement(
        mesh, unsmoothed,
        medmesh::reconstruction::slice_aligned_box(volume, args.clamp_pixels * in_plane,
                                                   0.5 * args.interp_spacing.value_or(in_plane)));
  }
  if (!args.frame.empty()) {
    const auto target = medmesh::parse_world_frame(args.frame);
    if (mesh.frame == medmesh::WorldFrame::Unknown)
      throw medmesh::Error(medmesh::ErrorKind::InvalidArgument,
                           "--frame: the mask's own frame is unknown (NRRD without space), cannot convert");
    medmesh::convert_frame(mesh, *target);
  }
  const std::string slice = mesh.slice_direction ? vec_text(*mesh.slice_direction) : "unknown";
  medmesh::io::MeshWriteOptions write;
  write.draco_position_bits = args.draco_bits;
  // Segments of a SEG keep their numbers where the format can carry them (Draco).
  if (medmesh::io::mesh_format_from_path(args.output) == medmesh::io::MeshFormat::Draco)
    write.vertex_labels = vertex_labels;
  write.comment = std::string("frame=") + medmesh::to_string(mesh.frame) + " slice_direction=" + slice +
                  " source=medmesh mc " + std::filesystem::path(args.input).filename().string() +
                  (args.label ? " label=" + std::to_string(*args.label) : std::string(" label=all")) +
                  " interpolate=" + args.interpolate + (args.smooth.empty() ? "" : " smooth=" + args.smooth);
  medmesh::io::write_mesh_file(mesh, args.output, write);
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  const double volume_mm3 = medmesh::signed_volume(mesh), area = medmesh::surface_area(mesh);
  if (args.json) {
    nlohmann::json j = {
        {"input", args.input},
        {"output", args.output},
        {"dims", volume.dims},
        {"spacing_mm", {volume.spacing()[0], volume.spacing()[1], volume.spacing()[2]}},
        {"source_type", medmesh::to_string(volume.source_type)},
        {"label", args.label ? nlohmann::json(*args.label) : nlohmann::json("all")},
        {"segments", vertex_labels.empty() ? nlohmann::json(nullptr) : nlohmann::json(layers.present_labels())},
        {"interpolate", args.interpolate},
        {"smooth", args.smooth.empty() ? nlohmann::json(nullptr) : nlohmann::json(args.smooth)},
        {"vertices", mesh.num_vertices()},
        {"faces", mesh.num_faces()},
        {"volume_mm3", volume_mm3},
        {"area_mm2", area},
        {"frame", medmesh::to_string(mesh.frame)},
        {"seconds", seconds}};
    if (mesh.slice_direction)
      j["slice_direction"] = {(*mesh.slice_direction)[0] + 0.0, (*mesh.slice_direction)[1] + 0.0,
                              (*mesh.slice_direction)[2] + 0.0};
    std::cout << j.dump() << "\n";
  } else {
    std::cerr << "wrote " << args.output << ": " << mesh.num_faces() << " faces, " << mesh.num_vertices()
              << " vertices, volume " << volume_mm3 << " mm^3, area " << area << " mm^2, frame "
              << medmesh::to_string(mesh.frame) << ", slice direction " << slice << ", " << seconds << " s\n";
  }
}

const medmesh::cli::CommandRegistration mc_command{
    "mc", "Mask volume (NIfTI/NRRD/DICOM SEG) to a closed surface mesh by Marching Cubes", [](CLI::App& app) {
      auto args = std::make_shared<McArgs>();
      app.add_option("MASK", args->input,
                     "mask volume: .nii, .nii.gz, .nrrd, .seg.nrrd, or a DICOM SEG .dcm (each segment its own "
                     "surface; .drc keeps the segment numbers as the per-vertex 'label' attribute)")
          ->required()
          ->check(CLI::ExistingFile);
      app.add_option("OUT", args->output, "output mesh; the extension picks the format (.ply .obj .stl .off .drc)")
          ->required();
      auto* label =
          app.add_option("--label", args->label, "extract voxels with this label (DICOM SEG: segment number)");
      app.add_flag("--all", args->all, "extract all non-zero voxels (default; a DICOM SEG: every segment)")
          ->excludes(label);
      app.add_option(
             "--interpolate", args->interpolate,
             "none: MC of the mask; sdf: shape-based slice interpolation (Raya & Udupa 1990), linear "
             "between slices, then MC; pchip: the same with a monotone cubic over four slices; catmull-rom: a "
             "cubic with "
             "central-difference slopes; spline: a natural cubic spline; slice-aware: medmesh's "
             "slice-aware reconstruction (Catmull-Rom, domed caps, windowed sinc, consistency clamp); implicit: "
             "the constrained higher-order implicit (Lempitsky 2010) started from slice-aware's interpolant")
          ->check(CLI::IsMember({"none", "sdf", "pchip", "catmull-rom", "spline", "slice-aware", "implicit"}));
      app.add_option("--clamp-slices", args->clamp_slices,
                     "clamp of the slice distance maps, in slice spacings (default 1)")
          ->check(CLI::PositiveNumber);
      app.add_flag("--consistency-clamp", args->consistency_clamp,
                   "after --smooth, move every vertex back within half a pixel in-plane and half a fine step "
                   "along the slice axis of where the interpolation put it");
      app.add_option("--clamp-pixels", args->clamp_pixels,
                     "in-plane half-extent of the consistency box, in pixels (slice-aware and --consistency-clamp)")
          ->check(CLI::Range(0.0, 10.0))
          ->capture_default_str();
      app.add_flag("--dome-caps", args->dome_caps,
                   "empty slices next to the object continue the last contour's distance (domed caps)");
      app.add_option("--interp-spacing", args->interp_spacing,
                     "slice spacing (mm) of the interpolated grid; default: the in-plane spacing")
          ->check(CLI::PositiveNumber);
      app.add_option("--smooth", args->smooth, "run this comparison filter on the mesh (see `medmesh smooth`)");
      app.add_option("--frame", args->frame,
                     "output frame; default: the mask's own (RAS for NIfTI, LPS for NRRD and DICOM)")
          ->check(CLI::IsMember({"ras", "lps", "RAS", "LPS"}));
      app.add_option("--slice-direction", args->slice_direction,
                     "slice axis stored with the mesh: x, y, z or X,Y,Z in the mask's world frame; "
                     "default: the voxel axis with the largest spacing");
      app.add_option("--draco-bits", args->draco_bits, "Draco position quantization bits")->check(CLI::Range(1, 30));
      app.add_flag("--json", args->json, "print one JSON report on stdout");
      return [args] { run(*args); };
    }};

}  // namespace
