// Pair generation for phantoms and real HR masks (docs/algorithms.md, "Training pairs and phantoms"; defaults
// in PairParams: k = 4, HR 0.5 mm, reference grid 0.25 mm projected onto f = 0, mask blur sigma 0.75 voxel).
#include "medmesh/synth/synth_pair.hpp"

#include <algorithm>
#include <fstream>
#include <string>

#include "medmesh/error.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/limits.hpp"
#include "medmesh/synth/gaussian_blur.hpp"
#include "medmesh/synth/phantom_sampling.hpp"
#include "medmesh/topology/mesh_cleaning.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace medmesh::synth {
namespace {

void check_common(const PairParams& params) {
  if (params.k < 1 || params.k > 16)
    throw Error(ErrorKind::InvalidArgument, "slice step k must be in 1..16, got " + std::to_string(params.k));
  if (params.axis && (*params.axis < 0 || *params.axis > 2))
    throw Error(ErrorKind::InvalidArgument, "slice axis must be 0, 1 or 2");
}

void check_grid_size(const MaskVolume& grid, const char* what) {
  const double voxels =
      static_cast<double>(grid.dims[0]) * static_cast<double>(grid.dims[1]) * static_cast<double>(grid.dims[2]);
  if (voxels > static_cast<double>(InputLimits{}.max_voxels))
    throw Error(ErrorKind::TooLarge,
                std::string(what) + " grid would have " + std::to_string(voxels) + " voxels; use a larger spacing");
}

std::size_t count_foreground(const MaskVolume& mask) {
  return static_cast<std::size_t>(
      std::count_if(mask.labels.begin(), mask.labels.end(), [](std::int32_t l) { return l != 0; }));
}

double voxel_volume(const MaskVolume& mask) {
  return std::abs(mask.voxel_to_world.topLeftCorner<3, 3>().determinant());
}

Vec3 axis_direction(const MaskVolume& mask, int axis) { return mask.voxel_to_world.block<3, 1>(0, axis).normalized(); }

nlohmann::json dims_json(const MaskVolume& mask) { return {mask.dims[0], mask.dims[1], mask.dims[2]}; }

// Coarse mask, its noise and its MC mesh: the part both pair kinds share.
void make_coarse(SynthPair& pair, int axis, const PairParams& params, const Progress& progress) {
  progress.report("synth: coarse slices", 0.5);
  pair.coarse_mask = keep_every_kth_slice(pair.hr_mask, axis, params.k);
  const std::size_t flipped = add_slice_boundary_noise(pair.coarse_mask, axis, params.noise);
  if (count_foreground(pair.coarse_mask) == 0)
    throw Error(ErrorKind::Unusable, "no kept slice meets the shape; use a smaller k");
  const Vec3 direction = axis_direction(pair.hr_mask, axis);
  volume::MarchingCubesParams mc;
  mc.slice_direction = direction;
  pair.coarse = volume::marching_cubes(pair.coarse_mask, mc);
  pair.coarse.frame = pair.coarse_mask.frame;
  pair.coarse.slice_direction = direction;

  auto& meta = pair.meta;
  meta["k"] = params.k;
  meta["axis"] = std::string(1, axis_name(axis));
  meta["slice_direction"] = vec_json(direction);
  meta["hr_spacing"] = vec_json(pair.hr_mask.spacing());
  meta["coarse_spacing"] = vec_json(pair.coarse_mask.spacing());
  meta["noise"] = {{"amplitude_voxels", params.noise.amplitude_voxels},
                   {"min_wavelength_mm", params.noise.min_wavelength_mm},
                   {"max_wavelength_mm", params.noise.max_wavelength_mm},
                   {"waves", params.noise.waves},
                   {"seed", params.noise.seed},
                   {"flipped_voxels", flipped}};
  meta["frame"] = to_string(pair.coarse_mask.frame);
}

void finish_meta(SynthPair& pair) {
  const topology::CleaningReport coarse_report = topology::inspect_mesh(pair.coarse);
  const topology::CleaningReport reference_report = topology::inspect_mesh(pair.reference);
  pair.meta["counts"] = {{"hr_dims", dims_json(pair.hr_mask)},
                         {"hr_foreground_voxels", count_foreground(pair.hr_mask)},
                         {"coarse_dims", dims_json(pair.coarse_mask)},
                         {"coarse_foreground_voxels", count_foreground(pair.coarse_mask)},
                         {"coarse_vertices", pair.coarse.num_vertices()},
                         {"coarse_faces", pair.coarse.num_faces()},
                         {"reference_vertices", pair.reference.num_vertices()},
                         {"reference_faces", pair.reference.num_faces()}};
  pair.meta["volumes_mm3"] = {
      {"hr_mask", static_cast<double>(count_foreground(pair.hr_mask)) * voxel_volume(pair.hr_mask)},
      {"coarse_mask", static_cast<double>(count_foreground(pair.coarse_mask)) * voxel_volume(pair.coarse_mask)},
      {"coarse_mesh", signed_volume(pair.coarse)},
      {"reference_mesh", signed_volume(pair.reference)}};
  pair.meta["closed"] = {{"coarse", coarse_report.closed}, {"reference", reference_report.closed}};
  pair.meta["files"] = {{"hr_mask", "hr_mask.nii.gz"},
                        {"coarse_mask", "coarse_mask.nii.gz"},
                        {"coarse", "coarse.ply"},
                        {"reference", "reference.ply"}};
}

}  // namespace

char axis_name(int axis) { return axis == 0 ? 'x' : axis == 1 ? 'y' : 'z'; }

SynthPair make_phantom_pair(const Phantom& phantom, const PairParams& params, const Progress& progress) {
  check_common(params);
  for (double s : {params.hr_spacing, params.ref_spacing})
    if (!(s >= 0.05 && s <= 10.0))
      throw Error(ErrorKind::InvalidArgument, "phantom spacings must be in [0.05, 10] mm, got " + std::to_string(s));
  if (!(params.margin_mm >= 0.0 && params.margin_mm <= 100.0))
    throw Error(ErrorKind::InvalidArgument, "margin must be in [0, 100] mm");
  const int axis = params.axis.value_or(2);
  // A 1 mm probe finds every part at least ~1 mm thick (all phantom kinds are).
  const Box box = tight_bounds(phantom, 1.0);

  SynthPair pair;
  progress.report("synth: high-resolution mask", 0.0);
  pair.hr_mask = grid_around(box, params.hr_spacing, params.margin_mm);
  // Grow the far end along the slice axis so the kept slices span the HR grid exactly.
  auto& n = pair.hr_mask.dims[axis];
  n = (n - 1 + params.k - 1) / params.k * params.k + 1;
  check_grid_size(pair.hr_mask, "high-resolution");
  const std::vector<float> hr_field = sample_phantom(phantom, pair.hr_mask);
  pair.hr_mask.labels.resize(hr_field.size());
  std::transform(hr_field.begin(), hr_field.end(), pair.hr_mask.labels.begin(),
                 [](float f) { return f < 0.0f ? 1 : 0; });
  if (count_foreground(pair.hr_mask) == 0)
    throw Error(ErrorKind::Unusable, "phantom has no voxel inside at this spacing");

  const nlohmann::json parameters = phantom.parameters();
  pair.meta["source"] = "phantom";
  pair.meta["phantom"] = {{"kind", to_string(phantom.kind())},
                          {"parameters", parameters},
                          {"bounds_min", vec_json(box.min)},
                          {"bounds_max", vec_json(box.max)}};
  pair.meta["rotation"] = parameters.contains("rotation")
                              ? parameters["rotation"]
                              : nlohmann::json{{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
  const auto volume = phantom.analytic_volume();
  pair.meta["analytic_volume_mm3"] = volume ? nlohmann::json(*volume) : nlohmann::json(nullptr);
  make_coarse(pair, axis, params, progress);

  progress.report("synth: reference surface", 0.7);
  MaskVolume grid = grid_around(box, params.ref_spacing, params.margin_mm);
  check_grid_size(grid, "reference");
  std::vector<float> field = sample_phantom(phantom, grid);
  for (float& v : field) v = -v;
  pair.reference = volume::marching_cubes_field(field, grid, 0.0);
  double projected = 0.0;
  if (params.project_reference) projected = project_to_zero_set(pair.reference, phantom);
  topology::clean_mesh(pair.reference);
  pair.reference.frame = WorldFrame::RAS;
  pair.reference.slice_direction = pair.coarse.slice_direction;
  pair.meta["reference"] = {
      {"method", params.project_reference ? "mc_of_phantom_field_projected" : "mc_of_phantom_field"},
      {"spacing_mm", params.ref_spacing},
      {"max_projection_mm", projected}};
  finish_meta(pair);
  progress.report("synth: pair", 1.0);
  return pair;
}

SynthPair make_mask_pair(const MaskVolume& hr, const PairParams& params, const Progress& progress) {
  check_common(params);
  if (hr.labels.size() != hr.num_voxels() || hr.num_voxels() == 0)
    throw Error(ErrorKind::InvalidArgument, "high-resolution mask has no voxels");
  const int axis = params.axis.value_or(hr.slice_axis());
  SynthPair pair;
  progress.report("synth: high-resolution mask", 0.0);
  pair.hr_mask = hr;
  pair.hr_mask.source_type = VoxelType::UInt8;
  for (auto& label : pair.hr_mask.labels) label = label != 0 ? 1 : 0;
  if (count_foreground(pair.hr_mask) == 0) throw Error(ErrorKind::Unusable, "high-resolution mask is empty");
  pair.meta["source"] = "mask";
  pair.meta["rotation"] = nlohmann::json{{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
  pair.meta["analytic_volume_mm3"] = nullptr;
  make_coarse(pair, axis, params, progress);

  progress.report("synth: reference surface", 0.7);
  const std::vector<float> blurred = gaussian_blur_indicator(pair.hr_mask, params.blur_sigma_voxels);
  pair.reference = volume::marching_cubes_field(blurred, pair.hr_mask, 0.5);
  topology::clean_mesh(pair.reference);
  pair.reference.frame = pair.hr_mask.frame;
  pair.reference.slice_direction = pair.coarse.slice_direction;
  pair.meta["reference"] = {
      {"method", "mc_of_blurred_hr_mask"}, {"blur_sigma_voxels", params.blur_sigma_voxels}, {"level", 0.5}};
  finish_meta(pair);
  progress.report("synth: pair", 1.0);
  return pair;
}

void write_pair(const SynthPair& pair, const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error(ErrorKind::Internal, "cannot create " + dir.string() + ": " + ec.message());
  volume::write_nifti_file(pair.hr_mask, dir / "hr_mask.nii.gz");
  volume::write_nifti_file(pair.coarse_mask, dir / "coarse_mask.nii.gz");
  io::MeshWriteOptions options;
  options.binary = true;
  options.comment = std::string("medmesh synth coarse MC mesh; frame ") + to_string(pair.coarse.frame);
  io::write_mesh_file(pair.coarse, dir / "coarse.ply", options);
  options.comment = std::string("medmesh synth reference surface; frame ") + to_string(pair.reference.frame);
  io::write_mesh_file(pair.reference, dir / "reference.ply", options);
  std::ofstream meta(dir / "meta.json");
  meta << pair.meta.dump(2) << "\n";
  if (!meta) throw Error(ErrorKind::Internal, "cannot write " + (dir / "meta.json").string());
}

}  // namespace medmesh::synth
