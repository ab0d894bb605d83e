#pragma once
// Thick-slice inputs from high-resolution masks (docs/algorithms.md, "Training pairs and phantoms"): keep
// every k-th slice (nearest subsampling), optionally with slice-by-slice contour jitter like manual tracing.
#include <cstddef>
#include <cstdint>

#include "medmesh/mask_volume.hpp"

namespace medmesh::synth {

// Coarse voxel c along `axis` is HR slice c*k (slice 0 kept); spacing along the axis becomes k
// times the HR spacing, the other axes and the origin stay. Slices past the HR grid are empty, so
// the coarse grid always reaches the last HR slice. Labels become 0/1 (non-zero = inside).
MaskVolume keep_every_kth_slice(const MaskVolume& hr, int axis, int k);

struct SliceNoiseParams {
  double amplitude_voxels = 0.0;   // largest contour displacement; 0 = no noise
  double min_wavelength_mm = 8.0;  // contour wiggles of a slice-by-slice tracing, not pixel noise
  double max_wavelength_mm = 30.0;
  int waves = 6;
  std::uint64_t seed = 0;
};

// Per slice normal to `axis`, moves the contour by a smooth random 2D field n(u, v) (|n| <=
// amplitude, independent per slice): a voxel is inside when its signed in-slice distance to the
// contour is below n. Returns how many voxels flipped.
std::size_t add_slice_boundary_noise(MaskVolume& mask, int axis, const SliceNoiseParams& params);

}  // namespace medmesh::synth
