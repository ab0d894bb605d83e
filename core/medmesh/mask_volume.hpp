#pragma once
// A segmentation mask: voxel labels on a grid with its voxel->world affine (mm) and frame.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "medmesh/mesh.hpp"

namespace medmesh {

enum class VoxelType { UInt8, Int16, UInt16, Int32, Float32, Float64, Int8 };
const char* to_string(VoxelType type) noexcept;

struct MaskVolume {
  std::array<std::int64_t, 3> dims{0, 0, 0};                     // i (fastest), j, k
  Eigen::Matrix4d voxel_to_world = Eigen::Matrix4d::Identity();  // voxel centres -> mm
  WorldFrame frame = WorldFrame::Unknown;
  VoxelType source_type = VoxelType::UInt8;  // type in the file the labels came from
  std::vector<std::int32_t> labels;          // dims[0]*dims[1]*dims[2], i fastest

  std::size_t num_voxels() const { return static_cast<std::size_t>(dims[0] * dims[1] * dims[2]); }
  std::size_t index(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return static_cast<std::size_t>(i + dims[0] * (j + dims[1] * k));
  }
  std::int32_t at(std::int64_t i, std::int64_t j, std::int64_t k) const { return labels[index(i, j, k)]; }
  // Length of each voxel axis in mm (the columns of the affine's linear part).
  Eigen::Vector3d spacing() const;
  // Voxel axis with the largest spacing; on ties the highest axis (the third for isotropic).
  int slice_axis() const;
  // That axis as a world unit vector.
  Vec3 slice_direction() const;
  // Distinct non-zero labels, ascending.
  std::vector<std::int32_t> present_labels() const;
};

}  // namespace medmesh
