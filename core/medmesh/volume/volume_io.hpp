#pragma once
// Mask volume decoding: NIfTI-1/-2 (.nii, .nii.gz) through nifti_clib, NRRD (.nrrd, .seg.nrrd)
// through teem. Sizes are checked against InputLimits from the header, before loading voxels.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <vector>

#include "medmesh/limits.hpp"
#include "medmesh/volume/mask_volume.hpp"

namespace medmesh::io {

enum class VolumeFormat { Nifti, NiftiGz, Nrrd };

std::optional<VolumeFormat> volume_format_from_path(const std::filesystem::path& path);
std::optional<VolumeFormat> sniff_volume_format(std::span<const std::uint8_t> bytes);

// NIfTI: sform if sform_code > 0, else qform if qform_code > 0, else pixdim; frame RAS.
// NRRD: space directions / space origin; frame LPS (RAS spaces are converted).
MaskVolume read_volume(std::span<const std::uint8_t> bytes, std::optional<VolumeFormat> format,
                       const InputLimits& limits = {});
MaskVolume read_volume_file(const std::filesystem::path& path, const InputLimits& limits = {});

// Writes NIfTI-1 (.nii or .nii.gz by extension) with sform and qform from the affine; labels as
// uint8 when they fit, else int16/int32. An LPS volume is converted to RAS on write.
void write_nifti_file(const MaskVolume& volume, const std::filesystem::path& path);

// Full control of the stored header, for tests and the synthetic-data generator.
struct NiftiWriteOptions {
  std::optional<VoxelType> type;  // nullopt: smallest of uint8/int16/int32 holding the labels
  bool sform = true;              // sform_code 1 (scanner) with the affine
  bool qform = true;              // qform_code 1 with the affine's rotation (shear is lost)
  int version = 1;                // 1: NIfTI-1 (348-byte header), 2: NIfTI-2 (540 bytes)
  double scl_slope = 0.0;         // 0: no scaling; else stored = (label - scl_inter) / scl_slope
  double scl_inter = 0.0;
};
void write_nifti_file(const MaskVolume& volume, const std::filesystem::path& path,
                      const NiftiWriteOptions& options);

}  // namespace medmesh::io
