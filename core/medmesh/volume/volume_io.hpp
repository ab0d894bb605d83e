#pragma once
// Mask volume decoding: NIfTI-1/-2 (.nii, .nii.gz) through nifti_clib, NRRD (.nrrd, .seg.nrrd)
// through teem, DICOM Segmentation (.dcm) through DCMTK's dcmseg. Sizes are checked against
// InputLimits from the header, before loading voxels.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <vector>

#include "medmesh/limits.hpp"
#include "medmesh/mask_volume.hpp"
#include "medmesh/sandbox.hpp"

namespace medmesh::volume {

enum class VolumeFormat { Nifti, NiftiGz, Nrrd, DicomSeg };

std::optional<VolumeFormat> volume_format_from_path(const std::filesystem::path& path);
std::optional<VolumeFormat> sniff_volume_format(std::span<const std::uint8_t> bytes);

// A segmentation as label maps ("layers") on one grid: same dims, affine and frame. Each label
// lives in exactly one layer and labels never overlap inside a layer, so segments that overlap
// (DICOM SEG with SegmentsOverlap YES, a skull inside a head) sit in different layers and keep
// their own surfaces. NIfTI and NRRD give one layer; a SEG gives one layer unless segments
// overlap, then more (greedily: a segment joins the first layer it does not overlap).
struct LabelLayers {
  std::vector<MaskVolume> layers;
  // True when every label is a segment of its own (DICOM SEG, label = Segment Number): callers
  // make one surface per label by default. False for label maps, whose default surface is the
  // union of all non-zero voxels.
  bool per_segment = false;

  // Distinct non-zero labels over all layers, ascending.
  std::vector<std::int32_t> present_labels() const;
  // The layer holding `label`; throws Error(Unusable) naming the present labels when absent.
  const MaskVolume& layer_of(std::int32_t label) const;
};

// NIfTI: sform if sform_code > 0, else qform if qform_code > 0, else pixdim; frame RAS.
// NRRD: space directions / space origin; frame LPS (RAS spaces are converted).
// DICOM SEG (BINARY, FRACTIONAL thresholded at half the Maximum Fractional Value): frames sorted
// along the slice normal, slice spacing from the Image Position (Patient) of the frames (never
// Slice Thickness), empty frames omitted between present ones filled (the grid spans the first to
// the last frame present), LPS affine from Image Orientation/Position (Patient) and Pixel Spacing
// (oblique is fine); labels = Segment Numbers. One stack of parallel planes on one grid only.
// The decoders (nifti_clib, teem, DCMTK) run in the sandbox of medmesh/sandbox.hpp unless
// `options.sandboxed` is false, so a library crash or bomb fails one call, not the process.
LabelLayers read_volume_layers(std::span<const std::uint8_t> bytes, std::optional<VolumeFormat> format,
                               const InputLimits& limits = {}, const DecodeOptions& options = {});
LabelLayers read_volume_layers_file(const std::filesystem::path& path, const InputLimits& limits = {});
// The single layer; a SEG with overlapping segments throws Error(Unusable) (use the layers).
MaskVolume read_volume(std::span<const std::uint8_t> bytes, std::optional<VolumeFormat> format,
                       const InputLimits& limits = {}, const DecodeOptions& options = {});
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
void write_nifti_file(const MaskVolume& volume, const std::filesystem::path& path, const NiftiWriteOptions& options);

}  // namespace medmesh::volume
