// Shape-based interpolation (Raya & Udupa 1990; Herman et al. 1992): signed 2-D distance per slice
// (exact EDT, distance_transform.cpp), linear or monotone cubic (PCHIP) along the slice axis onto
// slices target_spacing apart
// (default: in-plane spacing), then marching_cubes_field at 0. Distances are clamped to one slice
// spacing: on spheres sliced 2-5 mm apart that beat 0.5, 2, 4 and no clamp in distance and volume.
#include "medmesh/volume/shape_interpolation.hpp"

#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/slice_stack.hpp"

namespace medmesh::volume {

InterpolatedField interpolate_slices(const MaskVolume& volume, const ShapeInterpolationParams& params) {
  const SliceStack stack(volume, params);
  return {stack.field(), stack.geometry()};
}

// Slices along the third voxel axis (the usual case): Marching Cubes asks for the fine rows
// directly, so the fine field (4 bytes a sample, ~0.5 GB for a 512 x 512 CT at 0.8 mm) is never
// stored; other slice axes go through the stored field.
Mesh shape_interpolated_surface(const MaskVolume& volume, const ShapeInterpolationParams& params) {
  const SliceStack stack(volume, params);
  Mesh mesh =
      stack.slice_axis() == 2
          ? marching_cubes_rows(stack.geometry(), 0.0,
                                [&stack](std::int64_t k, std::int64_t j, float* row) { stack.fine_row(k, j, row); })
          : marching_cubes_field(stack.field(), stack.geometry(), 0.0);
  mesh.slice_direction = volume.slice_direction();  // the fine grid is near-isotropic
  return mesh;
}

}  // namespace medmesh::volume
