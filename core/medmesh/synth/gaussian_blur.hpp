#pragma once
// Separable Gaussian blur of a mask's binary indicator, the "lightly smoothed HR mask" whose 0.5 iso-surface
// serves as reference for real masks (docs/algorithms.md, "Training pairs and phantoms"); zero outside the
// grid.
#include <vector>

#include "medmesh/mask_volume.hpp"

namespace medmesh::synth {

// sigma in voxels along every axis; kernel truncated at 3 sigma. Non-zero labels count as 1.
std::vector<float> gaussian_blur_indicator(const MaskVolume& mask, double sigma_voxels);

}  // namespace medmesh::synth
