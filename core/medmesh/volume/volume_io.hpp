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

}  // namespace medmesh::io
