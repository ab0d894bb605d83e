#pragma once
// Marching Cubes (Lorensen & Cline 1987) on a voxel grid, in world coordinates through the
// volume's full affine. Closed, 2-manifold, outward-oriented and deterministic output.
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "medmesh/mask_volume.hpp"
#include "medmesh/mesh.hpp"

namespace medmesh::volume {

struct MarchingCubesParams {
  std::optional<std::int32_t> label;    // extract voxels == label; nullopt: all non-zero voxels
  double level = 0.5;                   // iso level on the binary indicator
  std::optional<Vec3> slice_direction;  // overrides the volume's own slice axis on the mesh
};

// Binary mask surface. Throws Error(Unusable) for an empty mask or an absent label.
Mesh marching_cubes(const MaskVolume& volume, const MarchingCubesParams& params = {});

// Iso-surface of a scalar field sampled on the grid of `geometry` (dims/affine/frame used;
// labels ignored) where `inside` means field > level; used for signed-distance fields.
Mesh marching_cubes_field(std::span<const float> field, const MaskVolume& geometry, double level);

// The same for a field that is computed instead of stored: rows(k, j, out) writes the dims[0]
// samples of grid row j of layer k. Rows are asked for from several threads, some twice (at slab
// edges), so `rows` must be a pure function of (k, j).
using FieldRows = std::function<void(std::int64_t k, std::int64_t j, float* out)>;
Mesh marching_cubes_rows(const MaskVolume& geometry, double level, const FieldRows& rows);

}  // namespace medmesh::volume
