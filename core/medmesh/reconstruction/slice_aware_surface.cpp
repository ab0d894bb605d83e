// The slice-aware pipeline: constrained_implicit_surface (or shape_interpolated_surface) →
// windowed_sinc → clamp_displacement.
#include "medmesh/reconstruction/slice_aware_surface.hpp"

#include <algorithm>

#include "medmesh/filters/filter_progress.hpp"

namespace medmesh::reconstruction {

double in_plane_spacing(const MaskVolume& volume) {
  const int axis = volume.slice_axis();
  const Eigen::Vector3d s = volume.spacing();
  return std::min(s[(axis + 1) % 3], s[(axis + 2) % 3]);
}

filters::DisplacementBox slice_aligned_box(const MaskVolume& volume, double in_plane_mm, double axial_mm) {
  const int axis = volume.slice_axis();
  const Vec3 d = volume.slice_direction();
  Vec3 u = volume.voxel_to_world.block<3, 1>(0, (axis + 1) % 3);
  u = (u - u.dot(d) * d).normalized();  // Gram–Schmidt: sheared grids still get an orthonormal box
  filters::DisplacementBox box;
  box.axes = {u, d.cross(u), d};
  box.half_extent_mm = Vec3(in_plane_mm, in_plane_mm, axial_mm);
  return box;
}

Mesh slice_aware_surface(const MaskVolume& volume, const SliceAwareParams& params, const Progress& progress,
                         MeshTopology* rings) {
  progress.report("slice-aware: interpolation", 0.0);
  const double in_plane = in_plane_spacing(volume);
  volume::ShapeInterpolationParams interpolation = params.interpolation;
  if (!interpolation.target_spacing_mm) interpolation.target_spacing_mm = params.axial_step_pixels * in_plane;
  Mesh mesh = params.implicit ? volume::constrained_implicit_surface(volume, interpolation, *params.implicit,
                                                                     filters::sub_progress(progress, 0.05, 0.35))
                              : volume::shape_interpolated_surface(volume, interpolation);
  if (!params.smooth) {
    if (rings) *rings = MeshTopology::build_vertex_rings(mesh);
    return mesh;
  }
  progress.report("slice-aware: smoothing", 0.4);
  const Positions interpolated = mesh.vertices;
  MeshTopology topo = MeshTopology::build_vertex_rings(mesh);
  filters::windowed_sinc(mesh, topo, params.smoothing, filters::sub_progress(progress, 0.4, 0.95));
  if (params.consistency_clamp) {
    filters::clamp_displacement(mesh, interpolated,
                                slice_aligned_box(volume, params.clamp_in_plane_pixels * in_plane,
                                                  0.5 * volume::fine_slice_step(volume, interpolation)));
  }
  progress.report("slice-aware: done", 1.0);
  if (rings) *rings = std::move(topo);
  return mesh;
}

}  // namespace medmesh::reconstruction
