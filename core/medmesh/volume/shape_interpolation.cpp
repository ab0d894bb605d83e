// Shape-based interpolation (Raya & Udupa 1990; Herman et al. 1992): signed 2-D distance per slice
// (exact EDT, distance_transform.cpp), linear along the slice axis onto slices target_spacing apart
// (default: in-plane spacing), then marching_cubes_field at 0. Distances are clamped to one slice
// spacing: on spheres sliced 2-5 mm apart that beat 0.5, 2, 4 and no clamp in distance and volume.
#include "medmesh/volume/shape_interpolation.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"
#include "medmesh/volume/distance_transform.hpp"
#include "medmesh/volume/marching_cubes.hpp"

namespace medmesh {

InterpolatedField interpolate_slices(const MaskVolume& volume, const ShapeInterpolationParams& params) {
  for (const std::int64_t d : volume.dims)
    if (d <= 0) throw Error(ErrorKind::InvalidArgument, "shape interpolation: volume has a zero dimension");
  if (volume.labels.size() != volume.num_voxels())
    throw Error(ErrorKind::InvalidArgument, "shape interpolation: label array does not match the dimensions");
  const auto selected = [&params](std::int32_t v) { return params.label ? v == *params.label : v != 0; };
  if (std::none_of(volume.labels.begin(), volume.labels.end(), selected))
    throw Error(ErrorKind::Unusable, params.label ? "shape interpolation: label " + std::to_string(*params.label) +
                                                        " is absent from the mask"
                                                  : std::string("shape interpolation: the mask is empty"));
  const int axis = volume.slice_axis(), ua = (axis + 1) % 3, va = (axis + 2) % 3;
  const int a = std::min(ua, va), b = std::max(ua, va);  // in-plane axes, a fastest in memory
  const Eigen::Vector3d spacing = volume.spacing();
  const double target = params.target_spacing_mm.value_or(std::min(spacing[a], spacing[b]));
  if (!(target > 0) || !std::isfinite(target))
    throw Error(ErrorKind::InvalidArgument, "shape interpolation: target spacing must be positive");
  if (!(params.clamp_slices > 0)) throw Error(ErrorKind::InvalidArgument, "shape interpolation: clamp must be positive");
  const double clamp = params.clamp_slices * spacing[axis];
  const std::int64_t n = volume.dims[axis], na = volume.dims[a], nb = volume.dims[b];
  // Fine samples span coarse slice coordinates [-1, n] (one virtual empty slice beyond each end).
  const std::int64_t fine = static_cast<std::int64_t>(std::ceil(double(n + 1) * spacing[axis] / target - 1e-9)) + 1;
  const double step = double(n + 1) / double(fine - 1);
  const std::uint64_t fine_voxels = static_cast<std::uint64_t>(fine) * static_cast<std::uint64_t>(na * nb);
  if (fine_voxels > params.max_field_voxels)
    throw Error(ErrorKind::TooLarge, "shape interpolation: fine grid of " + std::to_string(fine_voxels) +
                                         " samples exceeds the limit of " + std::to_string(params.max_field_voxels));

  const auto voxel_index = [&](std::array<std::int64_t, 3> idx) { return volume.index(idx[0], idx[1], idx[2]); };
  const std::size_t plane = static_cast<std::size_t>(na * nb);
  std::vector<std::vector<float>> sdf(static_cast<std::size_t>(n));
  parallel_for(
      static_cast<std::size_t>(n),
      [&](std::size_t s) {
        std::vector<std::uint8_t> mask(plane);
        std::array<std::int64_t, 3> idx{};
        idx[axis] = static_cast<std::int64_t>(s);
        bool any = false;
        for (std::int64_t v = 0; v < nb; ++v)
          for (std::int64_t u = 0; u < na; ++u) {
            idx[a] = u;
            idx[b] = v;
            any |= (mask[static_cast<std::size_t>(u + na * v)] = selected(volume.labels[voxel_index(idx)]) ? 1 : 0);
          }
        // Empty slices stay empty vectors, read as -clamp like the virtual end slices.
        if (any) sdf[s] = signed_distance_2d(mask, na, nb, spacing[a], spacing[b], clamp);
      },
      1);

  InterpolatedField out;
  out.geometry.dims = volume.dims;
  out.geometry.dims[axis] = fine;
  out.geometry.frame = volume.frame;
  Eigen::Matrix4d fine_to_coarse = Eigen::Matrix4d::Identity();
  fine_to_coarse(axis, axis) = step;
  fine_to_coarse(axis, 3) = -1.0;
  out.geometry.voxel_to_world = volume.voxel_to_world * fine_to_coarse;
  out.field.resize(static_cast<std::size_t>(fine_voxels));
  const MaskVolume& g = out.geometry;
  parallel_for(
      static_cast<std::size_t>(fine),
      [&](std::size_t f) {
        const double c = -1.0 + double(f) * step;
        const std::int64_t k0 = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(c)), -1, n - 1);
        const float w = static_cast<float>(std::clamp(c - double(k0), 0.0, 1.0));
        const auto slice = [&](std::int64_t k) -> const std::vector<float>* {
          return k >= 0 && k < n && !sdf[static_cast<std::size_t>(k)].empty() ? &sdf[static_cast<std::size_t>(k)] : nullptr;
        };
        const std::vector<float>* s0 = slice(k0);
        const std::vector<float>* s1 = slice(k0 + 1);
        const float empty = static_cast<float>(-clamp);
        std::array<std::int64_t, 3> idx{};
        idx[axis] = static_cast<std::int64_t>(f);
        for (std::int64_t v = 0; v < nb; ++v)
          for (std::int64_t u = 0; u < na; ++u) {
            const std::size_t p = static_cast<std::size_t>(u + na * v);
            const float d0 = s0 ? (*s0)[p] : empty, d1 = s1 ? (*s1)[p] : empty;
            idx[a] = u;
            idx[b] = v;
            out.field[g.index(idx[0], idx[1], idx[2])] = (1 - w) * d0 + w * d1;
          }
      },
      1);
  return out;
}

Mesh shape_interpolated_surface(const MaskVolume& volume, const ShapeInterpolationParams& params) {
  const InterpolatedField f = interpolate_slices(volume, params);
  Mesh mesh = marching_cubes_field(f.field, f.geometry, 0.0);
  mesh.slice_direction = volume.slice_direction();  // the fine grid is near-isotropic
  return mesh;
}

}  // namespace medmesh
