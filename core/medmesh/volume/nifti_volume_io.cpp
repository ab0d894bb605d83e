// NIfTI-1/-2 reading and writing through nifti_clib (NIfTI-1 standard, "method 3 > 2 > 1":
// sform if sform_code > 0, else qform, else pixdim). nifti_clib only reads named files, so the
// bytes go to a private temp file: gzip is inflated here, capped at the size the header claims.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <optional>

#include <nifti2_io.h>
#include <zlib.h>

#include "medmesh/volume/gzip_stream.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "medmesh/volume/volume_io_internal.hpp"

namespace medmesh::volume {
namespace {

// Inflated bytes decoded before the header is parsed: the header plus typical extensions.
constexpr std::size_t kHeaderPrefixBytes = 1u << 20;
// The farthest vox_offset read: header and extensions of a mask are kilobytes; an offset past this
// is refused rather than skipped over (a tiny file could otherwise claim gigabytes of padding).
constexpr std::uint64_t kMaxVoxOffset = 16u << 20;

void quiet_nifti() {
  static std::once_flag once;
  std::call_once(once, [] { nifti_set_debug_level(0); });
}

struct NiftiImage {
  nifti_image* nim = nullptr;
  ~NiftiImage() {
    if (nim) nifti_image_free(nim);
  }
};

void write_file(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw Error(ErrorKind::Internal, "nifti: cannot write " + path.string());
}

VoxelType voxel_type(int datatype) {
  switch (datatype) {
    case DT_UINT8: return VoxelType::UInt8;
    case DT_INT8: return VoxelType::Int8;
    case DT_INT16: return VoxelType::Int16;
    case DT_UINT16: return VoxelType::UInt16;
    case DT_INT32: return VoxelType::Int32;
    case DT_FLOAT32: return VoxelType::Float32;
    case DT_FLOAT64: return VoxelType::Float64;
    default:
      throw Error(ErrorKind::UnsupportedFormat,
                  std::string("nifti: voxel datatype ") + nifti_datatype_string(datatype) +
                      " is not a label type (uint8, int8, int16, uint16, int32, float32, float64)");
  }
}

int nifti_datatype(VoxelType type) {
  switch (type) {
    case VoxelType::UInt8: return DT_UINT8;
    case VoxelType::Int8: return DT_INT8;
    case VoxelType::Int16: return DT_INT16;
    case VoxelType::UInt16: return DT_UINT16;
    case VoxelType::Int32: return DT_INT32;
    case VoxelType::Float32: return DT_FLOAT32;
    case VoxelType::Float64: return DT_FLOAT64;
  }
  throw Error(ErrorKind::InvalidArgument, "nifti: unknown voxel type");
}

// dim[0] (the number of dimensions) in 1..7 in the byte order nifti_clib will read it in: the file's
// own, which sizeof_hdr tells (`native_size` read without a swap). The header conversion loops over
// dim[1..dim[0]] of its stack copy before it checks dim[0]: a NIfTI-2 dim[0] of 0x7474747474747474
// wrote past the header until the stack overflowed (read_volume_fuzzer), and so did a big-endian
// file whose dim[0] read 4 only in the other byte order (the check once took either order).
template <class Int>
void require_dimension_count(Int dim0, bool swapped) {
  if (swapped) nifti_swap_Nbytes(1, sizeof(Int), &dim0);
  if (dim0 < 1 || dim0 > 7) throw Error(ErrorKind::InvalidInput, "nifti: dim[0] outside 1..7");
}

// The image description from a single-file NIfTI-1 ("n+1") or NIfTI-2 ("n+2") header in memory,
// either byte order. Two-file pairs (.hdr/.img) and ANALYZE have no voxels here and are refused.
nifti_image* header_image(std::span<const std::uint8_t> file) {
  const int version = file.size() >= sizeof(nifti_1_header)
                          ? nifti_header_version(reinterpret_cast<const char*>(file.data()), file.size())
                          : -1;
  nifti_image* nim = nullptr;
  if (version == 1) {
    nifti_1_header h;
    std::memcpy(&h, file.data(), sizeof h);
    if (std::memcmp(h.magic, "ni1", 4) == 0)
      throw Error(ErrorKind::UnsupportedFormat, "nifti: a two-file header (.hdr/.img, magic ni1); send one .nii");
    if (std::memcmp(h.magic, "n+1", 4) != 0)
      throw Error(ErrorKind::InvalidInput, "nifti: the NIfTI-1 magic is not \"n+1\" (ANALYZE or a damaged header)");
    require_dimension_count(h.dim[0], h.sizeof_hdr != int(sizeof(nifti_1_header)));
    nim = nifti_convert_n1hdr2nim(h, "upload.nii");
  } else if (version == 2 && file.size() >= sizeof(nifti_2_header)) {
    nifti_2_header h;
    std::memcpy(&h, file.data(), sizeof h);
    if (std::memcmp(h.magic, "ni2", 4) == 0)
      throw Error(ErrorKind::UnsupportedFormat, "nifti: a two-file header (.hdr/.img, magic ni2); send one .nii");
    if (std::memcmp(h.magic, "n+2\0\r\n\032\n", 8) != 0)
      throw Error(ErrorKind::InvalidInput, "nifti: the NIfTI-2 magic is not \"n+2\" with its line-end check bytes");
    require_dimension_count(h.dim[0], h.sizeof_hdr != int(sizeof(nifti_2_header)));
    nim = nifti_convert_n2hdr2nim(h, "upload.nii");
  }
  if (!nim) throw Error(ErrorKind::InvalidInput, "nifti: not a valid NIfTI-1/-2 header");
  return nim;
}

// Header sanity and limits, before any voxel is read.
std::uint64_t check_header(const nifti_image& nim, const InputLimits& limits) {
  if (nim.ndim < 1 || nim.ndim > 7) throw Error(ErrorKind::InvalidInput, "nifti: dim[0] outside 1..7");
  for (int d = 4; d <= nim.dim[0]; ++d)
    if (nim.dim[d] != 1)
      throw Error(ErrorKind::UnsupportedFormat, "nifti: " + std::to_string(nim.dim[0]) +
                                                    "-D image; only 3-D masks (extra dimensions of size 1) are read");
  std::uint64_t voxels = 1;
  for (int d = 1; d <= 3; ++d) {
    const std::int64_t n = d <= nim.dim[0] ? nim.dim[d] : 1;
    if (n <= 0) throw Error(ErrorKind::InvalidInput, "nifti: non-positive dimension in the header");
    if (!detail::checked_mul(voxels, static_cast<std::uint64_t>(n), voxels))
      throw Error(ErrorKind::TooLarge, "nifti: header dimensions overflow");
  }
  if (voxels > limits.max_voxels)
    throw Error(ErrorKind::TooLarge, "nifti: " + std::to_string(voxels) + " voxels exceed the limit of " +
                                         std::to_string(limits.max_voxels));
  std::uint64_t bytes = 0;
  if (nim.nbyper <= 0 || !detail::checked_mul(voxels, static_cast<std::uint64_t>(nim.nbyper), bytes) ||
      bytes > limits.max_decompressed_bytes)
    throw Error(ErrorKind::TooLarge, "nifti: voxel data exceeds the decompressed size limit");
  voxel_type(nim.datatype);
  if (nim.iname_offset < 0) throw Error(ErrorKind::InvalidInput, "nifti: negative vox_offset");
  if (static_cast<std::uint64_t>(nim.iname_offset) > kMaxVoxOffset)
    throw Error(ErrorKind::InvalidInput, "nifti: vox_offset " + std::to_string(nim.iname_offset) +
                                             " is past the largest header and extensions read (16 MiB)");
  return static_cast<std::uint64_t>(nim.iname_offset) + bytes;
}

Eigen::Matrix4d world_affine(const nifti_image& nim) {
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity();
  const nifti_dmat44* m = nim.sform_code > 0 ? &nim.sto_xyz : nim.qform_code > 0 ? &nim.qto_xyz : nullptr;
  if (m) {
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) a(r, c) = m->m[r][c];
  } else {
    // "Method 1" (no orientation): pixdim only; a zero spacing is read as 1 mm.
    const double d[3] = {nim.dx, nim.dy, nim.dz};
    for (int c = 0; c < 3; ++c) a(c, c) = std::isfinite(d[c]) && d[c] != 0 ? std::abs(d[c]) : 1.0;
  }
  if (!a.allFinite() || std::abs(a.topLeftCorner<3, 3>().determinant()) < 1e-12)
    throw Error(ErrorKind::InvalidInput, "nifti: voxel-to-world matrix is singular or not finite");
  return a;
}

// nifti_image_write in nifti_clib 3.0.1 emits no header for NIFTI_FTYPE_NIFTI2_1 (only the voxels),
// so NIfTI-2 is assembled here from the library's own header conversion.
void write_nifti2(const nifti_image& nim, const std::filesystem::path& path, bool gz) {
  nifti_2_header hdr{};
  if (nifti_convert_nim2n2hdr(&nim, &hdr) != 0)
    throw Error(ErrorKind::Internal, "nifti: cannot build a NIfTI-2 header");
  hdr.sizeof_hdr = 540;
  hdr.vox_offset = 544;  // header plus the 4-byte (empty) extension flag
  std::memcpy(hdr.magic, "n+2\0\r\n\032\n", 8);
  std::vector<std::uint8_t> out(544 + static_cast<std::size_t>(nim.nvox) * static_cast<std::size_t>(nim.nbyper), 0);
  std::memcpy(out.data(), &hdr, sizeof hdr);
  std::memcpy(out.data() + 544, nim.data, out.size() - 544);
  if (gz) {
    gzFile f = gzopen(path.c_str(), "wb");
    const bool ok = f && gzwrite(f, out.data(), static_cast<unsigned>(out.size())) == static_cast<int>(out.size());
    if (f) gzclose(f);
    if (!ok) throw Error(ErrorKind::Internal, "nifti: cannot write " + path.string());
  } else {
    write_file(path, out);
  }
}

}  // namespace

namespace detail {

MaskVolume read_nifti(std::span<const std::uint8_t> bytes, const InputLimits& limits) {
  quiet_nifti();
  const bool gz = bytes.size() >= 2 && bytes[0] == 0x1f && bytes[1] == 0x8b;
  std::optional<GzipStream> inflater;
  std::vector<std::uint8_t> inflated;
  std::span<const std::uint8_t> file = bytes;
  if (gz) {
    inflater.emplace(bytes, "nifti");
    inflated.resize(kHeaderPrefixBytes);
    inflated.resize(inflater->read(inflated.data(), inflated.size()));
    file = inflated;
  }
  NiftiImage image;
  image.nim = header_image(file);
  const std::uint64_t needed = check_header(*image.nim, limits);
  // Inflate only what the (validated) header says is there, so a gzip bomb stops at `needed`, and
  // grow with what actually arrives, so a few bytes claiming a large grid allocate little.
  while (gz && inflated.size() < needed && !inflater->finished()) {
    const std::size_t had = inflated.size();
    inflated.resize(
        static_cast<std::size_t>(std::min<std::uint64_t>(needed, std::max<std::uint64_t>(2 * had, 1u << 16))));
    const std::size_t got = inflater->read(inflated.data() + had, inflated.size() - had);
    inflated.resize(had + got);
    if (got == 0) break;
  }
  if (gz) file = inflated;  // again: growing may have moved the buffer
  check_data_length("nifti", file.size(), needed);
  if (gz) inflater->expect_end();  // also checks the CRC

  nifti_image& nim = *image.nim;
  const std::size_t data_bytes = static_cast<std::size_t>(needed - static_cast<std::uint64_t>(nim.iname_offset));
  std::vector<std::uint8_t> swapped;
  const void* voxels = file.data() + nim.iname_offset;
  if (nim.byteorder != nifti_short_order() && nim.swapsize > 1) {
    swapped.assign(file.begin() + nim.iname_offset, file.begin() + static_cast<std::ptrdiff_t>(needed));
    nifti_swap_Nbytes(static_cast<std::int64_t>(data_bytes) / nim.swapsize, nim.swapsize, swapped.data());
    voxels = swapped.data();
  }
  MaskVolume volume;
  for (int d = 0; d < 3; ++d) volume.dims[d] = d + 1 <= nim.dim[0] ? nim.dim[d + 1] : 1;
  volume.voxel_to_world = world_affine(nim);
  volume.frame = WorldFrame::RAS;
  volume.source_type = voxel_type(nim.datatype);
  const std::size_t n = volume.num_voxels();
  const double slope = nim.scl_slope, inter = nim.scl_inter;
  switch (volume.source_type) {
    case VoxelType::UInt8: convert_labels<std::uint8_t>(voxels, n, slope, inter, volume.labels, "nifti"); break;
    case VoxelType::Int8: convert_labels<std::int8_t>(voxels, n, slope, inter, volume.labels, "nifti"); break;
    case VoxelType::Int16: convert_labels<std::int16_t>(voxels, n, slope, inter, volume.labels, "nifti"); break;
    case VoxelType::UInt16: convert_labels<std::uint16_t>(voxels, n, slope, inter, volume.labels, "nifti"); break;
    case VoxelType::Int32: convert_labels<std::int32_t>(voxels, n, slope, inter, volume.labels, "nifti"); break;
    case VoxelType::Float32: convert_labels<float>(voxels, n, slope, inter, volume.labels, "nifti"); break;
    case VoxelType::Float64: convert_labels<double>(voxels, n, slope, inter, volume.labels, "nifti"); break;
  }
  return volume;
}

}  // namespace detail

void write_nifti_file(const MaskVolume& volume, const std::filesystem::path& path) {
  write_nifti_file(volume, path, NiftiWriteOptions{});
}

void write_nifti_file(const MaskVolume& volume, const std::filesystem::path& path, const NiftiWriteOptions& options) {
  quiet_nifti();
  if (volume.labels.size() != volume.num_voxels() || volume.num_voxels() == 0)
    throw Error(ErrorKind::InvalidArgument, "nifti: label array does not match the dimensions");
  const auto format = volume_format_from_path(path);
  if (!format || *format == VolumeFormat::Nrrd)
    throw Error(ErrorKind::InvalidArgument, "nifti: output name must end in .nii or .nii.gz");
  if (options.version != 1 && options.version != 2)
    throw Error(ErrorKind::InvalidArgument, "nifti: version must be 1 or 2");
  Eigen::Matrix4d affine = volume.voxel_to_world;
  if (volume.frame == WorldFrame::LPS) affine.row(0) *= -1, affine.row(1) *= -1;  // NIfTI is RAS

  const auto [lo, hi] = std::minmax_element(volume.labels.begin(), volume.labels.end());
  VoxelType type = options.type.value_or(*lo >= 0 && *hi <= 255          ? VoxelType::UInt8
                                         : *lo >= -32768 && *hi <= 32767 ? VoxelType::Int16
                                                                         : VoxelType::Int32);
  const std::int64_t dims[8] = {3, volume.dims[0], volume.dims[1], volume.dims[2], 1, 1, 1, 1};
  NiftiImage image;
  image.nim = nifti_make_new_nim(dims, nifti_datatype(type), 1);
  if (!image.nim) throw Error(ErrorKind::Internal, "nifti: cannot allocate the image");
  nifti_image& nim = *image.nim;
  const std::size_t n = volume.num_voxels();
  const bool scaled = options.scl_slope != 0;
  const auto stored = [&](std::size_t v) {
    const double x = volume.labels[v];
    return scaled ? (x - options.scl_inter) / options.scl_slope : x;
  };
  const auto fill = [&]<class T>(T*) {
    auto* dst = static_cast<T*>(nim.data);
    for (std::size_t v = 0; v < n; ++v)
      dst[v] = std::is_floating_point_v<T> ? static_cast<T>(stored(v)) : static_cast<T>(std::nearbyint(stored(v)));
  };
  switch (type) {
    case VoxelType::UInt8: fill(static_cast<std::uint8_t*>(nullptr)); break;
    case VoxelType::Int8: fill(static_cast<std::int8_t*>(nullptr)); break;
    case VoxelType::Int16: fill(static_cast<std::int16_t*>(nullptr)); break;
    case VoxelType::UInt16: fill(static_cast<std::uint16_t*>(nullptr)); break;
    case VoxelType::Int32: fill(static_cast<std::int32_t*>(nullptr)); break;
    case VoxelType::Float32: fill(static_cast<float*>(nullptr)); break;
    case VoxelType::Float64: fill(static_cast<double*>(nullptr)); break;
  }
  nim.scl_slope = options.scl_slope;
  nim.scl_inter = scaled ? options.scl_inter : 0.0;
  nim.intent_code = NIFTI_INTENT_LABEL;
  nim.xyz_units = NIFTI_UNITS_MM;
  const Eigen::Vector3d spacing = affine.topLeftCorner<3, 3>().colwise().norm().transpose();
  nim.dx = nim.pixdim[1] = spacing[0];
  nim.dy = nim.pixdim[2] = spacing[1];
  nim.dz = nim.pixdim[3] = spacing[2];
  nifti_dmat44 m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.m[r][c] = affine(r, c);
  nim.sform_code = options.sform ? NIFTI_XFORM_SCANNER_ANAT : 0;
  if (options.sform) nim.sto_xyz = m;
  nim.qform_code = options.qform ? NIFTI_XFORM_SCANNER_ANAT : 0;
  if (options.qform) {
    double dx, dy, dz;
    nifti_dmat44_to_quatern(m, &nim.quatern_b, &nim.quatern_c, &nim.quatern_d, &nim.qoffset_x, &nim.qoffset_y,
                            &nim.qoffset_z, &dx, &dy, &dz, &nim.qfac);
    nim.pixdim[0] = nim.qfac;
  }
  std::error_code ec;
  std::filesystem::remove(path, ec);
  if (options.version == 2) {
    write_nifti2(nim, path, *format == VolumeFormat::NiftiGz);
  } else {
    if (nifti_set_filenames(image.nim, path.c_str(), 0, 1) != 0)
      throw Error(ErrorKind::InvalidArgument, "nifti: cannot use output name " + path.string());
    nim.nifti_type = NIFTI_FTYPE_NIFTI1_1;
    nifti_image_write(image.nim);
  }
  if (!std::filesystem::exists(path, ec) || std::filesystem::file_size(path, ec) == 0)
    throw Error(ErrorKind::Internal, "nifti: writing " + path.string() + " failed");
}

}  // namespace medmesh::volume
