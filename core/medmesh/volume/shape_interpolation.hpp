#pragma once
// Shape-based slice interpolation (Raya & Udupa 1990, IEEE TMI 9(1); Herman, Zheng & Bucholtz
// 1992, IEEE CG&A 12(3)): per-slice signed distance maps, linear along the slice axis on a fine
// grid, surface at level 0 — the classic volume-side alternative to smoothing the MC mesh.
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "medmesh/mask_volume.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/volume/sample_field.hpp"
#include "medmesh/volume/slice_prior.hpp"

namespace medmesh::volume {

enum class SliceInterpolation {
  Linear,         // the classic method: a chord between two slices
  Pchip,          // monotone cubic Hermite over four slices (Fritsch & Carlson 1980): C1, no overshoot
  CatmullRom,     // cubic Hermite with central-difference slopes (Keys 1981): C1, third order
  NaturalSpline,  // interpolating cubic spline through every slice of the column: C2, fourth order
};

struct ShapeInterpolationParams {
  SliceInterpolation interpolation = SliceInterpolation::Linear;
  // Empty slices near the object take minus the distance (mm) to the nearest non-empty slice's
  // foreground instead of a flat -clamp, so the surface closes in a dome that follows the last
  // contour instead of a flat lid half a slice out. Needs clamp_slices > 1 to reach past one slice.
  bool dome_caps = false;
  std::optional<std::int32_t> label;             // voxels == label; nullopt: all non-zero voxels
  std::optional<double> target_spacing_mm;       // fine slice spacing; default: the finer in-plane spacing
  double clamp_slices = 1.0;                     // |distance| clamp in coarse slice spacings (also the
                                                 // value of empty slices and of the caps beyond the stack)
  std::uint64_t max_field_voxels = 400'000'000;  // fine-grid guard (1.6 GB of floats)
  // Learned correction between the kept slices (slice_prior.hpp); trained for the cubic
  // interpolants with the slice-aware defaults. Null: the interpolant alone.
  std::shared_ptr<const SlicePrior> prior;
};

// The interpolated field on its fine grid: `geometry` carries dims and the fine voxel->world affine
// (world coordinates of the original volume); one virtual empty slice is added at each end so the
// surface closes half a slice beyond the outermost slices, as binary MC does. In-plane the grid is
// the selected voxels' bounding box grown past the clamp distance (the field is -clamp beyond).
struct InterpolatedField {
  SampleField field;    // mm, > 0 inside
  MaskVolume geometry;  // labels empty
};
InterpolatedField interpolate_slices(const MaskVolume& volume, const ShapeInterpolationParams& params = {});

// Spacing (mm) of that fine grid along the slice axis: the slice spacing over a whole number of
// steps, the fewest that are no longer than the target spacing.
double fine_slice_step(const MaskVolume& volume, const ShapeInterpolationParams& params = {});

// Marching Cubes of that field at 0; the mesh keeps the volume's frame and slice direction.
// Throws Error(Unusable) for an empty mask or an absent label, Error(TooLarge) past max_field_voxels.
Mesh shape_interpolated_surface(const MaskVolume& volume, const ShapeInterpolationParams& params = {});

}  // namespace medmesh::volume
