// Volume decoding entry points: format from the file name or the bytes' magic numbers, the
// input-size limit, then the NIfTI (nifti_volume_io.cpp) or NRRD (nrrd_volume_io.cpp) reader.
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
  return std::nullopt;
}

MaskVolume read_volume(std::span<const std::uint8_t> bytes, std::optional<VolumeFormat> format,
                       const InputLimits& limits) {
  if (bytes.empty()) throw Error(ErrorKind::InvalidInput, "volume: empty input");
  if (bytes.size() > limits.max_input_bytes)
    throw Error(ErrorKind::TooLarge, "volume: input of " + std::to_string(bytes.size()) +
                                         " bytes exceeds the limit of " + std::to_string(limits.max_input_bytes));
  // The bytes decide between NIfTI and NRRD when they are recognisable; a name only breaks ties.
  const std::optional<VolumeFormat> sniffed = sniff_volume_format(bytes);
  const std::optional<VolumeFormat> chosen = sniffed ? sniffed : format;
  if (!chosen)
    throw Error(ErrorKind::UnsupportedFormat, "volume: not a NIfTI (.nii, .nii.gz) or NRRD (.nrrd) file");
  if (*chosen == VolumeFormat::Nrrd) return detail::read_nrrd(bytes, limits);
  return detail::read_nifti(bytes, limits);
}

MaskVolume read_volume_file(const std::filesystem::path& path, const InputLimits& limits) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw Error(ErrorKind::InvalidInput, "volume: cannot read " + path.string() + ": " + ec.message());
  if (size > limits.max_input_bytes)
    throw Error(ErrorKind::TooLarge, "volume: " + path.string() + " exceeds the input size limit");
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  std::ifstream in(path, std::ios::binary);
  if (!in || !in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size)))
    throw Error(ErrorKind::InvalidInput, "volume: cannot read " + path.string());
  return read_volume(bytes, volume_format_from_path(path), limits);
}

}  // namespace medmesh::io
