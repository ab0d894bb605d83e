#pragma once
// Where between the kept slices of a thick-slice mask the error of a reconstruction lies: the
// distance from each reference vertex to the result, binned by its fractional height between the
// two kept slices around it and by |n·d| (walls ~0, caps ~1). docs/algorithms.md, "Diagnostics".
#include <array>
#include <cstddef>

#include <nlohmann/json.hpp>

#include "medmesh/mask_volume.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/metrics/triangle_index.hpp"

namespace medmesh::metrics {

// Kept slices of a mask: planes normal to `direction` (unit, world) at origin_mm + i * spacing_mm.
struct SliceGrid {
  Vec3 direction = Vec3::UnitZ();
  double origin_mm = 0.0;
  double spacing_mm = 1.0;
};
// The grid of a mask's largest-spacing voxel axis (its slice axis), in the mask's world frame.
SliceGrid slice_grid(const MaskVolume& mask);

struct SliceErrorBins {
  // Height bins: distance to the nearest kept slice over the spacing, t in [0, 0.5], 5 equal bins.
  static constexpr std::size_t kHeightBins = 5;
  std::array<double, kHeightBins> height_mean{};
  std::array<std::size_t, kHeightBins> height_count{};
  // Orientation bins of |n·d|: [0, 0.3) walls, [0.3, 0.7), [0.7, 0.9), [0.9, 1] caps.
  static constexpr std::array<double, 5> kOrientationEdges{0.0, 0.3, 0.7, 0.9, 1.0};
  std::array<double, 4> orientation_mean{};
  std::array<std::size_t, 4> orientation_count{};
};

// Reference vertices against the indexed result; reference normals are area-weighted vertex normals.
SliceErrorBins slice_error_bins(const TriangleIndex& result_index, const Mesh& reference, const SliceGrid& grid);

nlohmann::json to_json(const SliceErrorBins& bins);

}  // namespace medmesh::metrics
