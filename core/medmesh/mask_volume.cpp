// MaskVolume geometry helpers: voxel spacing, the slice axis rule of the README's "Coordinates and frames" (largest
// spacing, ties to the highest axis) and label inventory.
#include "medmesh/mask_volume.hpp"

#include <algorithm>

namespace medmesh {

const char* to_string(VoxelType type) noexcept {
  switch (type) {
    case VoxelType::UInt8: return "uint8";
    case VoxelType::Int16: return "int16";
    case VoxelType::UInt16: return "uint16";
    case VoxelType::Int32: return "int32";
    case VoxelType::Float32: return "float32";
    case VoxelType::Float64: return "float64";
    case VoxelType::Int8: return "int8";
  }
  return "unknown";
}

Eigen::Vector3d MaskVolume::spacing() const {
  return voxel_to_world.topLeftCorner<3, 3>().colwise().norm().transpose();
}

int MaskVolume::slice_axis() const {
  const Eigen::Vector3d s = spacing();
  // Relative tolerance so that 0.7 vs 0.70000001 (float headers) counts as a tie.
  const double tol = 1e-6 * s.maxCoeff();
  int axis = 2;
  for (int a = 1; a >= 0; --a)
    if (s[a] > s[axis] + tol) axis = a;
  return axis;
}

Vec3 MaskVolume::slice_direction() const {
  const Vec3 column = voxel_to_world.block<3, 1>(0, slice_axis());
  const double n = column.norm();
  return n > 0 ? Vec3(column / n) : Vec3::UnitZ();
}

std::vector<std::int32_t> MaskVolume::present_labels() const {
  std::vector<std::uint8_t> small(256, 0);  // dense bitmap for the common 0..255 range
  std::vector<std::int32_t> large;
  for (const std::int32_t v : labels) {
    if (v == 0) continue;
    if (v > 0 && v < 256)
      small[static_cast<std::size_t>(v)] = 1;
    else
      large.push_back(v);
  }
  std::sort(large.begin(), large.end());
  large.erase(std::unique(large.begin(), large.end()), large.end());
  std::vector<std::int32_t> out;
  for (std::int32_t v = 1; v < 256; ++v)
    if (small[static_cast<std::size_t>(v)]) out.push_back(v);
  out.insert(out.end(), large.begin(), large.end());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace medmesh
