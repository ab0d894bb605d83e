#pragma once
// Resource limits applied by every decoder before it allocates. The service sets them from flags
// and env vars; the CLI uses these defaults (generous for a workstation, bounded for a server).
#include <cstdint>

namespace medmesh {

struct InputLimits {
  std::uint64_t max_input_bytes = 1ull << 30;         // encoded bytes accepted at all
  std::uint64_t max_decompressed_bytes = 4ull << 30;  // after gzip (.nii.gz, .seg.nrrd)
  std::uint64_t max_vertices = 30'000'000;
  std::uint64_t max_faces = 60'000'000;
  std::uint64_t max_voxels = 1'200'000'000;            // 1024 x 1024 x ~1100
  std::uint64_t max_decode_memory_bytes = 8ull << 30;  // address-space cap of a sandboxed decode
  double decode_timeout_seconds = 300.0;               // wall clock of a sandboxed decode
};

}  // namespace medmesh
