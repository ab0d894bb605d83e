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

namespace medmesh::volume {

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
    const std::uint32_t le = std::uint32_t(bytes[0]) | std::uint32_t(bytes[1]) << 8 | std::uint32_t(bytes[2]) << 16 |
                             std::uint32_t(bytes[3]) << 24;
    const std::uint32_t be = std::uint32_t(bytes[3]) | std::uint32_t(bytes[2]) << 8 | std::uint32_t(bytes[1]) << 16 |
                             std::uint32_t(bytes[0]) << 24;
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
  throw Error(ErrorKind::Unusable, "label " + std::to_string(label) +
                                       " is absent from the mask; present labels: " + (list.empty() ? "none" : list));
}

namespace {

// LabelLayers across the sandbox: the flag, the layer count, then per layer its grid,
// frame, source type and labels.
void write_layers(SandboxSink& sink, const LabelLayers& l) {
  sink.value(std::uint8_t{l.per_segment});
  sink.value(std::uint64_t{l.layers.size()});
  for (const MaskVolume& v : l.layers) {
    sink.write(v.dims.data(), sizeof v.dims);
    sink.write(v.voxel_to_world.data(), 16 * sizeof(double));
    sink.value(static_cast<std::int32_t>(v.frame));
    sink.value(static_cast<std::int32_t>(v.source_type));
    sink.value(std::uint64_t{v.labels.size()});
    sink.write(v.labels.data(), v.labels.size() * sizeof(std::int32_t));
  }
}

LabelLayers read_layers(SandboxReader& r, const InputLimits& limits) {
  LabelLayers l;
  l.per_segment = r.value<std::uint8_t>() != 0;
  const std::uint64_t layers = r.count(limits.max_voxels, 3 * 8 + 16 * 8 + 16);
  for (std::uint64_t n = 0; n < layers; ++n) {
    MaskVolume& v = l.layers.emplace_back();
    r.read(v.dims.data(), sizeof v.dims);
    r.read(v.voxel_to_world.data(), 16 * sizeof(double));
    const auto frame = r.value<std::int32_t>(), type = r.value<std::int32_t>();
    if (frame < 0 || frame > static_cast<int>(WorldFrame::LPS) || type < 0 || type > static_cast<int>(VoxelType::Int8))
      r.malformed("frame or voxel type out of range");
    v.frame = static_cast<WorldFrame>(frame);
    v.source_type = static_cast<VoxelType>(type);
    v.labels.resize(r.count(limits.max_voxels, sizeof(std::int32_t)));
    r.read(v.labels.data(), v.labels.size() * sizeof(std::int32_t));
    if (v.dims[0] < 0 || v.dims[1] < 0 || v.dims[2] < 0 || v.labels.size() != v.num_voxels())
      r.malformed("labels do not match the dimensions");
  }
  if (l.layers.empty()) r.malformed("no layer");
  return l;
}

constexpr SandboxCodec<LabelLayers> kLayersCodec{write_layers, read_layers};

// `in_child`: running in the sandbox, where the decoder mutex was copied locked.
LabelLayers decode_layers(std::span<const std::uint8_t> bytes, VolumeFormat format, const InputLimits& limits,
                          bool in_child) {
  if (format == VolumeFormat::DicomSeg) return detail::read_dicom_seg(bytes, limits);
  LabelLayers out;
  out.layers.push_back(format == VolumeFormat::Nrrd ? detail::read_nrrd(bytes, limits, !in_child)
                                                    : detail::read_nifti(bytes, limits));
  return out;
}

const char* format_name(VolumeFormat format) {
  switch (format) {
    case VolumeFormat::Nifti: return "nifti";
    case VolumeFormat::NiftiGz: return "nifti (gzip)";
    case VolumeFormat::Nrrd: return "nrrd";
    case VolumeFormat::DicomSeg: return "dicom seg";
  }
  return "volume";
}

}  // namespace

LabelLayers read_volume_layers(std::span<const std::uint8_t> bytes, std::optional<VolumeFormat> format,
                               const InputLimits& limits, const DecodeOptions& options) {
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
  const VolumeFormat f = *chosen;
  if (!options.sandboxed) return decode_layers(bytes, f, limits, false);
  // The child's labels (int32 per voxel, a few layers at most) never exceed its memory cap.
  return run_sandboxed<LabelLayers>([&] { return decode_layers(bytes, f, limits, true); }, kLayersCodec, limits,
                                    limits.max_decode_memory_bytes, format_name(f), &detail::volume_decoder_mutex());
}

MaskVolume read_volume(std::span<const std::uint8_t> bytes, std::optional<VolumeFormat> format,
                       const InputLimits& limits, const DecodeOptions& options) {
  LabelLayers layers = read_volume_layers(bytes, format, limits, options);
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

}  // namespace medmesh::volume
