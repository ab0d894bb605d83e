#pragma once
// Training and test pairs (docs/algorithms.md, "Training pairs and phantoms"): a coarse stair-stepped MC mesh
// from every k-th slice of a high-resolution mask, and a staircase-free reference surface in the same RAS
// frame.
//
// Phantom pairs: HR mask = (f < 0) at hr_spacing; reference = MC of -f on a ref_spacing grid,
// vertices Newton-projected onto f = 0 (|f| at reference vertices ~1e-6 mm).
// Mask pairs (real HR masks): reference = MC at 0.5 of the indicator blurred with sigma voxels.
// Error floor of that reference, measured on analytic spheres (r = 11-29 mm, four seeds) voxelised
// at 0.5 mm: |distance to the true sphere| over reference vertices, mean / max in mm:
//   sigma 0.5 voxel: 0.066 / 0.21;  sigma 0.75 (default): 0.039 / 0.21;  sigma 1.0: 0.027 / 0.21
// (mean signed bias +0.002, -0.002, -0.008 mm; volume within 0.1-0.4 %). The max sits where the
// sphere grazes a voxel layer. Scores against a real-mask reference cannot resolve below this.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "medmesh/mask_volume.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"
#include "medmesh/synth/phantoms.hpp"
#include "medmesh/synth/slice_subsample.hpp"

namespace medmesh::synth {

struct PairParams {
  int k = 4;                // keep every k-th slice, 2..6 in the paper's range
  std::optional<int> axis;  // voxel axis of the slices; nullopt: the HR slice axis
  SliceNoiseParams noise;   // in-slice contour jitter of the coarse slices
  // Phantom pairs only:
  double hr_spacing = 0.5;        // mm, isotropic HR mask
  double ref_spacing = 0.25;      // mm, grid of the reference iso-surface
  double margin_mm = 2.0;         // around the phantom's bounding box
  bool project_reference = true;  // Newton-project reference vertices onto f = 0
  // Mask pairs only:
  double blur_sigma_voxels = 0.75;  // Gaussian blur of the HR indicator before MC at 0.5
};

struct SynthPair {
  MaskVolume hr_mask;
  MaskVolume coarse_mask;
  Mesh coarse;          // MC of coarse_mask, slice_direction set
  Mesh reference;       // outward, closed where the shape is
  nlohmann::json meta;  // everything but the case name and seed, which the caller adds
};

SynthPair make_phantom_pair(const Phantom& phantom, const PairParams& params, const Progress& progress = {});
SynthPair make_mask_pair(const MaskVolume& hr, const PairParams& params, const Progress& progress = {});

// Writes hr_mask.nii.gz, coarse_mask.nii.gz, coarse.ply (binary), reference.ply (binary) and
// meta.json into dir (created). Same pair -> byte-identical files.
void write_pair(const SynthPair& pair, const std::filesystem::path& dir);

// 'x'/'y'/'z' for axes 0/1/2.
char axis_name(int axis);

}  // namespace medmesh::synth
