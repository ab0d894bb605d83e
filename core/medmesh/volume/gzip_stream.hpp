#pragma once
// Bounded gzip inflation for the volume readers (.nii.gz, NRRD "encoding: gzip"): never produces
// more than asked for, reads concatenated members (pigz, bgzip), and refuses truncated streams,
// corrupt data and CRC mismatches (zlib checks the CRC-32 and length at each member's end).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include <zlib.h>

namespace medmesh::volume::detail {

class GzipStream {
 public:
  GzipStream(std::span<const std::uint8_t> compressed, std::string what);
  ~GzipStream();
  GzipStream(const GzipStream&) = delete;
  GzipStream& operator=(const GzipStream&) = delete;

  // Inflates up to `size` bytes into `out`; returns how many came (fewer only at the end).
  std::size_t read(std::uint8_t* out, std::size_t size);
  // Whether the last member has ended with no input left.
  bool finished() const { return finished_; }
  // Reads on to the end and refuses any inflated byte beyond what was read so far (data after
  // the image), a truncated stream or a bad CRC.
  void expect_end();

 private:
  z_stream zs_{};
  std::string what_;
  bool finished_ = false;
};

}  // namespace medmesh::volume::detail
