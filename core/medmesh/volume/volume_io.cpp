// Volume decoding entry points: format from the file name or the bytes' magic numbers, the
// input-size limit, then the NIfTI (nifti_volume_io.cpp), NRRD (nrrd_volume_io.cpp) or DICOM SEG
// (dicom_seg_volume_io.cpp) reader.
#include "medmesh/volume/volume_io.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <string>

#include "medmesh/error.hpp"
#include "medmesh/volume/volume_io_internal.hpp"

namespace medmesh::io {

std::optional<VolumeFormat> volume_format_from_path(const std::filesystem::path& path) {
  std::string name = path.filename().string();
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  const auto ends_with = [&name](const std::string& s) {
    return name.size() >= s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0;
  };
  if (ends_with(".nii.gz")) return VolumeFormat::NiftiGz;
  if (ends_with(".nii")) return VolumeFormat::Nifti;
  if (ends_with(".nrrd")) return VolumeFormat::Nrrd;  // also .seg.nrrd
  if (ends_with(".dcm")) return VolumeFormat::DicomSeg;
  return std::nullopt;
}

std::optional<VolumeFormat> sniff_volume_format(std::span<const std::uint8_t> bytes) {
  if (bytes.size() >= 2 && bytes[0] == 0x1f && bytes[1] == 0x8b) return VolumeFormat::NiftiGz;
  if (bytes.size() >= 7 && std::memcmp(bytes.data(), "NRRD000", 7) == 0) return VolumeFormat::Nrrd;
  const auto sizeof_hdr = [&](std::uint32_t want) {
    if (bytes.size() < 4) return false;
    const std::uint32_t le = std::uint32_t(bytes[0]) | std::uint32_t(bytes[1]) << 8 |
                             std::uint32_t(bytes[2]) << 16 | std::uint32_t(bytes[3]) << 24;
    const std::uint32_t be = std::uint32_t(bytes[3]) | std::uint32_t(bytes[2]) << 8 |
                             std::uint32_t(bytes[1]) << 16 | std::uint32_t(bytes[0]) << 24;
    return le == want || be == want;
  };
  if (bytes.size() >= 348 && sizeof_hdr(348) && std::memcmp(bytes.data() + 344, "n+1", 4) == 0)
    return VolumeFormat::Nifti;
  if (bytes.size() >= 540 && sizeof_hdr(540) && std::memcmp(bytes.data() + 4, "n+2", 4) == 0)
    return VolumeFormat::Nifti;
  // DICOM Part 10: a 128-byte preamble, then "DICM".
  if (bytes.size() >= 132 && std::memcmp(bytes.data() + 128, "DICM", 4) == 0) return VolumeFormat::DicomSeg;
  return std::nullopt;
}

std::vector<std::int32_t> LabelLayers::present_labels() const {
  std::vector<std::int32_t> all;
  for (const MaskVolume& layer : layers) {
    const std::vector<std::int32_t> p = layer.present_labels();
    all.insert(all.end(), p.begin(), p.end());
  }
  std::sort(all.begin(), all.end());
  all.erase(std::unique(all.begin(), all.end()), all.end());
  return all;
}

const MaskVolume& LabelLayers::layer_of(std::int32_t label) const {
  for (const MaskVolume& layer : layers)
    if (std::find(layer.labels.begin(), layer.labels.end(), label) != layer.labels.end()) return layer;
  const std::vector<std::int32_t> present = present_labels();
  std::string list;
  for (std::size_t i = 0; i < present.size() && i < 20; ++i) {
    if (i) list += ',';  // not `(i ? "," : "") + ...`: GCC 12 warns falsely about that (-Wrestrict)
    list += std::to_string(present[i]);
  }
  throw Error(ErrorKind::Unusable, "label " + std::to_string(label) + " is absent from the mask; present labels: " +
                                       (list.empty() ? "none" : list));
}

LabelLayers read_volume_layers(std::span<const std::uint8_t> bytes, std::optional<VolumeFormat> format,
                               const InputLimits& limits) {
  if (bytes.empty()) throw Error(ErrorKind::InvalidInput, "volume: empty input");
  if (bytes.size() > limits.max_input_bytes)
    throw Error(ErrorKind::TooLarge, "volume: input of " + std::to_string(bytes.size()) +
                                         " bytes exceeds the limit of " + std::to_string(limits.max_input_bytes));
  // The bytes decide the format when they are recognisable; a name only breaks ties.
  const std::optional<VolumeFormat> sniffed = sniff_volume_format(bytes);
  const std::optional<VolumeFormat> chosen = sniffed ? sniffed : format;
  if (!chosen)
    throw Error(ErrorKind::UnsupportedFormat,
                "volume: not a NIfTI (.nii, .nii.gz), NRRD (.nrrd) or DICOM Segmentation (.dcm) file");
  if (*chosen == VolumeFormat::DicomSeg) return detail::read_dicom_seg(bytes, limits);
  LabelLayers out;
  out.layers.push_back(*chosen == VolumeFormat::Nrrd ? detail::read_nrrd(bytes, limits) : detail::read_nifti(bytes, limits));
  return out;
}

MaskVolume read_volume(std::span<const std::uint8_t> bytes, std::optional<VolumeFormat> format,
                       const InputLimits& limits) {
  LabelLayers layers = read_volume_layers(bytes, format, limits);
  if (layers.layers.size() > 1)
    throw Error(ErrorKind::Unusable, "volume: the segmentation's segments overlap (" +
                                         std::to_string(layers.layers.size()) +
                                         " layers); they cannot share one label map");
  return std::move(layers.layers.front());
}

namespace {

std::vector<std::uint8_t> read_whole_file(const std::filesystem::path& path, const InputLimits& limits) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw Error(ErrorKind::InvalidInput, "volume: cannot read " + path.string() + ": " + ec.message());
  if (size > limits.max_input_bytes)
    throw Error(ErrorKind::TooLarge, "volume: " + path.string() + " exceeds the input size limit");
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  std::ifstream in(path, std::ios::binary);
  if (!in || !in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size)))
    throw Error(ErrorKind::InvalidInput, "volume: cannot read " + path.string());
  return bytes;
}

}  // namespace

LabelLayers read_volume_layers_file(const std::filesystem::path& path, const InputLimits& limits) {
  return read_volume_layers(read_whole_file(path, limits), volume_format_from_path(path), limits);
}

MaskVolume read_volume_file(const std::filesystem::path& path, const InputLimits& limits) {
  return read_volume(read_whole_file(path, limits), volume_format_from_path(path), limits);
}

}  // namespace medmesh::io
