// NRRD reading (teem, NRRD0005 format spec: space directions / space origin, raw and gzip
// encodings only: teem's ASCII reader scans tokens into a fixed stack buffer) from memory with
// fmemopen; output frame LPS. A 4-D .seg.nrrd (list axis of layers,
// as 3D Slicer writes overlapping segmentations) is merged into one label map when layers don't overlap.
#include <stdio.h>

#include <algorithm>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include <teem/nrrd.h>

#include "medmesh/volume/gzip_stream.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "medmesh/volume/volume_io_internal.hpp"

namespace medmesh::volume {
namespace {

std::string biff_message() {
  char* msg = biffGetDone(NRRD);
  std::string text = msg ? msg : "";
  free(msg);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  for (char& c : text)
    if (c == '\n') c = ';';
  return text;
}

struct NrrdHandles {
  Nrrd* nrrd = nrrdNew();
  NrrdIoState* nio = nrrdIoStateNew();
  FILE* file = nullptr;
  ~NrrdHandles() {
    if (file) fclose(file);
    nrrdIoStateNix(nio);
    nrrdNuke(nrrd);
  }
};

// The header as teem reads it (airOneLine): lines end in "\n", "\r\n" or a lone "\r", and the
// first empty line ends the header. Scanning it here, with teem's own line rule, is what keeps
// fields that open files or change where data starts from ever reaching teem.
struct NrrdHeaderScan {
  std::size_t data_offset = 0;  // first byte after the blank line
  std::string encoding = "raw";
};

std::string field_key(std::string_view line) {
  std::string key;
  for (const char c : line.substr(0, line.find(':')))
    if (c != ' ' && c != '\t') key += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return key;
}

std::string trimmed_lower(std::string_view text) {
  const std::size_t a = text.find_first_not_of(" \t"), b = text.find_last_not_of(" \t");
  std::string out(a == std::string_view::npos ? std::string_view{} : text.substr(a, b - a + 1));
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return out;
}

NrrdHeaderScan scan_header(std::span<const std::uint8_t> bytes) {
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()),
                              std::min<std::size_t>(bytes.size(), 1u << 20));
  NrrdHeaderScan scan;
  std::size_t at = 0;
  bool first = true, ended = false;
  while (at < text.size()) {
    const std::size_t eol = text.find_first_of("\r\n", at);
    if (eol == std::string_view::npos) break;  // a line without its end: truncated
    const std::string_view line = text.substr(at, eol - at);
    at = eol + (text[eol] == '\r' && eol + 1 < text.size() && text[eol + 1] == '\n' ? 2 : 1);
    if (line.empty()) {
      ended = true;
      break;
    }
    if (first || line.front() == '#') {  // magic line, comments
      first = false;
      continue;
    }
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos || (colon + 1 < line.size() && line[colon + 1] == '=')) continue;  // key:=value
    const std::string key = field_key(line);
    const std::string value = trimmed_lower(line.substr(colon + 1));
    if (key == "datafile")
      throw Error(ErrorKind::UnsupportedFormat, "nrrd: detached data files are not accepted; attach the data (.nrrd)");
    if ((key == "lineskip" || key == "byteskip") && value != "0")
      throw Error(ErrorKind::UnsupportedFormat,
                  "nrrd: '" + key + "' is only meaningful for detached data, which is not accepted");
    if (key == "encoding") scan.encoding = value;
  }
  if (!ended)
    throw Error(ErrorKind::InvalidInput,
                "nrrd: the header has no end (blank line) within 1 MiB: truncated or detached");
  if (scan.encoding != "raw" && scan.encoding != "gzip" && scan.encoding != "gz")
    throw Error(ErrorKind::UnsupportedFormat, "nrrd: encoding '" + scan.encoding.substr(0, 32) +
                                                  "' is not accepted; write the mask with raw or gzip encoding");
  scan.data_offset = at;
  return scan;
}

// teem's gzip reader does not check the CRC or what follows the stream, so the data is verified
// here first: exactly `data_bytes` inflated bytes, a correct CRC, nothing after the stream.
void check_data(std::span<const std::uint8_t> bytes, const NrrdHeaderScan& scan, std::uint64_t data_bytes) {
  const std::span<const std::uint8_t> data = bytes.subspan(std::min(scan.data_offset, bytes.size()));
  if (scan.encoding == "raw") return detail::check_data_length("nrrd", data.size(), data_bytes);
  detail::GzipStream stream(data, "nrrd");
  std::vector<std::uint8_t> scratch(std::min<std::uint64_t>(data_bytes, 1u << 20) + 1);
  std::uint64_t total = 0;
  while (total < data_bytes) {
    const std::size_t n = stream.read(
        scratch.data(), static_cast<std::size_t>(std::min<std::uint64_t>(scratch.size(), data_bytes - total)));
    if (n == 0) break;
    total += n;
  }
  detail::check_data_length("nrrd", total, data_bytes);
  stream.expect_end();
}

void read_nrrd_locked(std::span<const std::uint8_t> bytes, NrrdHandles& h, bool skip_data) {
  h.file = fmemopen(const_cast<std::uint8_t*>(bytes.data()), bytes.size(), "rb");
  if (!h.file) throw Error(ErrorKind::Internal, "nrrd: fmemopen failed");
  h.nio->skipData = skip_data ? AIR_TRUE : AIR_FALSE;
  if (nrrdRead(h.nrrd, h.file, h.nio) != 0) throw Error(ErrorKind::InvalidInput, "nrrd: " + biff_message());
}

// World matrix from the space a file declares to LPS (DICOM, 3D Slicer).
Eigen::Matrix3d to_lps(int space) {
  switch (space) {
    case nrrdSpaceLeftPosteriorSuperior: return Eigen::Matrix3d::Identity();
    case nrrdSpaceRightAnteriorSuperior: return Eigen::Vector3d(-1, -1, 1).asDiagonal();
    case nrrdSpaceLeftAnteriorSuperior: return Eigen::Vector3d(1, -1, 1).asDiagonal();
    default:
      throw Error(ErrorKind::UnsupportedFormat,
                  std::string("nrrd: space '") + airEnumStr(nrrdSpace, space) +
                      "' has no anatomical orientation; expected left-posterior-superior, "
                      "right-anterior-superior or left-anterior-superior");
  }
}

template <class T>
VoxelType labels_as(const Nrrd& nrrd, std::size_t count, std::vector<std::int32_t>& out, VoxelType type) {
  detail::convert_labels<T>(nrrd.data, count, 0, 0, out, "nrrd");
  return type;
}

VoxelType convert(const Nrrd& nrrd, std::size_t count, std::vector<std::int32_t>& out) {
  switch (nrrd.type) {
    case nrrdTypeChar: return labels_as<std::int8_t>(nrrd, count, out, VoxelType::Int8);
    case nrrdTypeUChar: return labels_as<std::uint8_t>(nrrd, count, out, VoxelType::UInt8);
    case nrrdTypeShort: return labels_as<std::int16_t>(nrrd, count, out, VoxelType::Int16);
    case nrrdTypeUShort: return labels_as<std::uint16_t>(nrrd, count, out, VoxelType::UInt16);
    case nrrdTypeInt: return labels_as<std::int32_t>(nrrd, count, out, VoxelType::Int32);
    case nrrdTypeFloat: return labels_as<float>(nrrd, count, out, VoxelType::Float32);
    case nrrdTypeDouble: return labels_as<double>(nrrd, count, out, VoxelType::Float64);
    default:
      throw Error(ErrorKind::UnsupportedFormat,
                  std::string("nrrd: voxel type '") + airEnumStr(nrrdType, nrrd.type) + "' is not a label type");
  }
}

// Layers of a 4-D segmentation into one label map. Layers reusing a label value are shifted
// above the previous layers' maxima so that segments stay distinct.
std::vector<std::int32_t> merge_layers(const std::vector<std::int32_t>& raw, std::size_t voxels, std::size_t layers,
                                       std::size_t layer_stride, std::size_t voxel_stride) {
  std::vector<std::vector<std::int32_t>> values(layers);
  for (std::size_t l = 0; l < layers; ++l) {
    std::vector<std::uint8_t> seen(256, 0);
    std::vector<std::int32_t>& v = values[l];
    for (std::size_t p = 0; p < voxels; ++p) {
      const std::int32_t x = raw[l * layer_stride + p * voxel_stride];
      if (x == 0) continue;
      if (x < 0) throw Error(ErrorKind::InvalidInput, "nrrd: negative label in a segmentation layer");
      if (x < 256) {
        if (!seen[static_cast<std::size_t>(x)]) seen[static_cast<std::size_t>(x)] = 1, v.push_back(x);
      } else if (v.empty() || v.back() != x) {
        v.push_back(x);
      }
    }
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
  }
  bool collide = false;
  for (std::size_t a = 0; a < layers && !collide; ++a)
    for (std::size_t b = a + 1; b < layers && !collide; ++b)
      for (const std::int32_t x : values[a])
        if (std::binary_search(values[b].begin(), values[b].end(), x)) {
          collide = true;
          break;
        }
  std::vector<std::int64_t> offset(layers, 0);
  for (std::size_t l = 1; collide && l < layers; ++l)
    offset[l] = offset[l - 1] + (values[l - 1].empty() ? 0 : values[l - 1].back());
  if (layers > 0 && offset.back() + (values.back().empty() ? 0 : values.back().back()) > INT32_MAX)
    throw Error(ErrorKind::InvalidInput, "nrrd: merged segment labels overflow int32");
  std::vector<std::int32_t> labels(voxels, 0);
  std::size_t overlaps = 0;
  for (std::size_t p = 0; p < voxels; ++p)
    for (std::size_t l = 0; l < layers; ++l) {
      const std::int32_t x = raw[l * layer_stride + p * voxel_stride];
      if (x == 0) continue;
      if (labels[p] != 0) ++overlaps;
      labels[p] = static_cast<std::int32_t>(x + offset[l]);
    }
  if (overlaps > 0)
    throw Error(ErrorKind::Unusable, "nrrd: segmentation layers overlap in " + std::to_string(overlaps) +
                                         " voxels; export the segments separately or without overlap");
  return labels;
}

}  // namespace

namespace detail {

std::mutex& volume_decoder_mutex() {
  static std::mutex m;
  return m;
}

MaskVolume read_nrrd(std::span<const std::uint8_t> bytes, const InputLimits& limits, bool lock) {
  const NrrdHeaderScan scan = scan_header(bytes);
  std::unique_lock<std::mutex> held;
  if (lock) held = std::unique_lock<std::mutex>(volume_decoder_mutex());
  nrrdStateVerboseIO = 0;
  {
    NrrdHandles header;
    read_nrrd_locked(bytes, header, true);
    const Nrrd& n = *header.nrrd;
    if (n.dim != 3 && n.dim != 4)
      throw Error(ErrorKind::UnsupportedFormat, "nrrd: " + std::to_string(n.dim) +
                                                    "-D data; expected a 3-D mask "
                                                    "or a 4-D segmentation with one list axis");
    std::uint64_t elements = 1, data_bytes = 0;
    for (unsigned a = 0; a < n.dim; ++a)
      if (n.axis[a].size == 0 || !checked_mul(elements, n.axis[a].size, elements))
        throw Error(ErrorKind::InvalidInput, "nrrd: axis sizes are zero or overflow");
    if (n.type <= nrrdTypeUnknown || n.type >= nrrdTypeBlock ||
        !checked_mul(elements, nrrdTypeSize[n.type], data_bytes))
      throw Error(ErrorKind::UnsupportedFormat, "nrrd: unsupported voxel type");
    std::uint64_t voxels = elements;
    if (n.dim == 4) {
      std::uint64_t spatial = 1;
      for (unsigned a = 0; a < n.dim; ++a)
        if (n.spaceDim == 0 || !std::isnan(n.axis[a].spaceDirection[0])) spatial *= n.axis[a].size;
      voxels = spatial;
    }
    if (voxels > limits.max_voxels)
      throw Error(ErrorKind::TooLarge, "nrrd: " + std::to_string(voxels) + " voxels exceed the limit of " +
                                           std::to_string(limits.max_voxels));
    if (data_bytes > limits.max_decompressed_bytes)
      throw Error(ErrorKind::TooLarge, "nrrd: voxel data exceeds the decompressed size limit");
    check_data(bytes, scan, data_bytes);
  }
  NrrdHandles full;
  read_nrrd_locked(bytes, full, false);
  const Nrrd& n = *full.nrrd;
  if (!n.data) throw Error(ErrorKind::InvalidInput, "nrrd: no voxel data");

  // Spatial axes carry a space direction; a 4-D file has exactly one other (list) axis.
  std::vector<unsigned> spatial;
  int list_axis = -1;
  for (unsigned a = 0; a < n.dim; ++a) {
    const bool has_direction = n.spaceDim > 0 && !std::isnan(n.axis[a].spaceDirection[0]);
    if (has_direction || (n.spaceDim == 0 && n.dim == 3))
      spatial.push_back(a);
    else if (list_axis < 0)
      list_axis = static_cast<int>(a);
    else
      throw Error(ErrorKind::UnsupportedFormat, "nrrd: more than one axis without a space direction");
  }
  if (spatial.size() != 3)
    throw Error(ErrorKind::UnsupportedFormat, "nrrd: expected three spatial axes with space directions");

  MaskVolume volume;
  Eigen::Matrix4d affine = Eigen::Matrix4d::Identity();
  if (n.spaceDim > 0) {
    if (n.spaceDim != 3) throw Error(ErrorKind::UnsupportedFormat, "nrrd: space dimension must be 3");
    const Eigen::Matrix3d lps = to_lps(n.space);
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) affine(r, c) = n.axis[spatial[static_cast<std::size_t>(c)]].spaceDirection[r];
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    for (int r = 0; r < 3; ++r) origin[r] = std::isnan(n.spaceOrigin[r]) ? 0.0 : n.spaceOrigin[r];
    affine.topLeftCorner<3, 3>() = lps * affine.topLeftCorner<3, 3>().eval();
    affine.block<3, 1>(0, 3) = lps * origin;
    volume.frame = WorldFrame::LPS;
  } else {
    // No space at all: voxel spacing only, orientation unknown.
    for (int c = 0; c < 3; ++c) {
      const double s = n.axis[spatial[static_cast<std::size_t>(c)]].spacing;
      affine(c, c) = std::isfinite(s) && s != 0 ? std::abs(s) : 1.0;
    }
    volume.frame = WorldFrame::Unknown;
  }
  if (!affine.allFinite() || std::abs(affine.topLeftCorner<3, 3>().determinant()) < 1e-12)
    throw Error(ErrorKind::InvalidInput, "nrrd: space directions are singular or not finite");
  volume.voxel_to_world = affine;
  for (int c = 0; c < 3; ++c)
    volume.dims[c] = static_cast<std::int64_t>(n.axis[spatial[static_cast<std::size_t>(c)]].size);

  const std::size_t elements = nrrdElementNumber(&n);
  std::vector<std::int32_t> raw;
  volume.source_type = convert(n, elements, raw);
  if (list_axis < 0) {
    volume.labels = std::move(raw);
  } else {
    // Strides: axis 0 is fastest. The spatial axes stay in order, so a voxel's offset is
    // p * voxel_stride only when the list axis is first or last.
    const std::size_t layers = n.axis[list_axis].size, voxels = elements / layers;
    if (list_axis == 0)
      volume.labels = merge_layers(raw, voxels, layers, 1, layers);
    else if (list_axis == 3)
      volume.labels = merge_layers(raw, voxels, layers, voxels, 1);
    else
      throw Error(ErrorKind::UnsupportedFormat, "nrrd: the list axis of a 4-D segmentation must be first or last");
  }
  return volume;
}

}  // namespace detail
}  // namespace medmesh::volume
