#pragma once
// Shared by the volume readers (not part of the public API): typed voxel buffers to int32 labels,
// and the per-format entry points behind read_volume_layers.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/limits.hpp"
#include "medmesh/mask_volume.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace medmesh::volume::detail {

// Rounds (optionally scaled) voxel values to labels: NaN counts as background, values that do not
// fit int32 are lying input. slope == 0 means "no scaling" (NIfTI convention).
template <class T>
void convert_labels(const void* data, std::size_t count, double slope, double inter, std::vector<std::int32_t>& out,
                    const char* what) {
  out.resize(count);
  const bool scaled = slope != 0 && std::isfinite(slope) && std::isfinite(inter) && !(slope == 1 && inter == 0);
  const auto* src = static_cast<const unsigned char*>(data);
  for (std::size_t n = 0; n < count; ++n) {
    T raw;
    std::memcpy(&raw, src + n * sizeof(T), sizeof(T));  // data may be unaligned
    if constexpr (std::is_integral_v<T> && sizeof(T) <= 2) {
      if (!scaled) {
        out[n] = static_cast<std::int32_t>(raw);  // NOLINT(bugprone-signed-char-misuse): Int8 voxels are signed
        continue;
      }
    }
    double v = static_cast<double>(raw);
    if (scaled) v = v * slope + inter;
    if (std::isnan(v)) {
      out[n] = 0;
      continue;
    }
    v = std::nearbyint(v);
    if (!(v >= std::numeric_limits<std::int32_t>::min() && v <= std::numeric_limits<std::int32_t>::max()))
      throw Error(ErrorKind::InvalidInput, std::string(what) + ": voxel value does not fit an int32 label");
    out[n] = static_cast<std::int32_t>(v);
  }
}

// a * b with overflow detection (header dimensions are untrusted).
inline bool checked_mul(std::uint64_t a, std::uint64_t b, std::uint64_t& out) {
  return !__builtin_mul_overflow(a, b, &out);
}

// Refuses voxel data that is shorter or longer than the header says: truncation, or bytes after
// the image (corrupt, concatenated or smuggled data).
inline void check_data_length(const char* what, std::uint64_t have, std::uint64_t needed) {
  if (have < needed)
    throw Error(ErrorKind::InvalidInput, std::string(what) + ": voxel data is truncated (" + std::to_string(have) +
                                             " of " + std::to_string(needed) + " bytes)");
  if (have > needed)
    throw Error(ErrorKind::InvalidInput, std::string(what) + ": " + std::to_string(have - needed) +
                                             " bytes follow the voxel data (a corrupt or concatenated file)");
}

// teem keeps global state (biff errors) and is not safe to call from two threads: in-process reads
// lock this; a sandboxed read holds it across fork() and its child (single-threaded) does not lock.
std::mutex& volume_decoder_mutex();

MaskVolume read_nifti(std::span<const std::uint8_t> bytes, const InputLimits& limits);
MaskVolume read_nrrd(std::span<const std::uint8_t> bytes, const InputLimits& limits, bool lock);
LabelLayers read_dicom_seg(std::span<const std::uint8_t> bytes, const InputLimits& limits);

}  // namespace medmesh::volume::detail
