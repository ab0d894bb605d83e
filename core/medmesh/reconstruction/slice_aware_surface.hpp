#pragma once
// Slice-aware reconstruction of a thick-slice mask (docs/algorithms.md, "Slice-aware
// reconstruction"): exact 2-D signed distances per kept slice, a cubic along the slice axis over
// four slices with domed caps and the model's learned prior, the constrained implicit on a grid refined
// to 1.5 in-plane pixels, Marching Cubes, windowed sinc in millimetres, then every vertex clamped
// back into its consistency box so the kept slices' pixel centres stay on their side. Defaults
// chosen on held-out pairs (bench/README.md).
#include <optional>

#include "medmesh/filters/displacement_clamp.hpp"
#include "medmesh/filters/windowed_sinc.hpp"
#include "medmesh/mask_volume.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"
#include "medmesh/volume/constrained_implicit.hpp"
#include "medmesh/volume/shape_interpolation.hpp"

namespace medmesh::reconstruction {

struct SliceAwareParams {
  volume::ShapeInterpolationParams interpolation = [] {
    volume::ShapeInterpolationParams p;
    p.interpolation = volume::SliceInterpolation::CatmullRom;
    p.dome_caps = true;
    p.clamp_slices = 2.0;
    return p;
  }();
  filters::WindowedSincParams smoothing = [] {
    filters::WindowedSincParams p;
    p.iterations = 40;
    p.pass_band = 0.05;
    return p;
  }();
  // The constrained implicit (constrained_implicit.hpp) on the interpolant before Marching Cubes:
  // a narrower band than Lempitsky's and a data term towards the interpolant (with the slice
  // prior's correction) keep thin parts and folds; nullopt: MC of the interpolant directly.
  std::optional<volume::ConstrainedImplicitParams> implicit = [] {
    volume::ConstrainedImplicitParams p;
    p.band_pixels = 2.0;
    p.data_weight = 2.0;
    return p;
  }();
  // Fine grid step along the slice axis, in in-plane pixels, when interpolation.target_spacing_mm
  // is unset (rounded down to a whole number of steps per slab). 1.5 matched 1 pixel in distance
  // with two thirds of the faces; with the implicit, 1 pixel is a little closer (bench/README.md,
  // "Constrained implicit") but makes 1.3x the faces, more than twice the input MC's on a CT organ.
  double axial_step_pixels = 1.5;
  bool smooth = true;
  bool consistency_clamp = true;  // needs smooth
  // Half-extent of the consistency box in-plane, in pixels. Half a pixel reaches the pixel centres
  // themselves; a little less keeps label-boundary pixels on their side as often as the truth does.
  double clamp_in_plane_pixels = 0.5;
};

// The consistency box of a mask's grid: axes = the slice direction and two in-plane directions
// orthogonal to it, half extents `in_plane_mm` in-plane and `axial_mm` along the slice axis.
filters::DisplacementBox slice_aligned_box(const MaskVolume& volume, double in_plane_mm, double axial_mm);

// The smaller in-plane spacing (mm) of a mask: the spacing of the fine grid by default.
double in_plane_spacing(const MaskVolume& volume);

// Closed surface of the selected voxels (params.interpolation.label) in the volume's frame, with its
// slice direction. Throws as shape_interpolated_surface; Cancelled via `progress`. `rings`, when
// given, receives the surface's vertex rings (the smoothing builds them anyway), for a caller that
// goes on with the same connectivity.
Mesh slice_aware_surface(const MaskVolume& volume, const SliceAwareParams& params = {}, const Progress& progress = {},
                         MeshTopology* rings = nullptr);

}  // namespace medmesh::reconstruction
