// Streaming zlib inflation with the gzip wrapper (window bits 15 + 32: gzip or zlib header).
#include "medmesh/volume/gzip_stream.hpp"

#include <algorithm>
#include <cstdint>

#include "medmesh/error.hpp"

namespace medmesh::volume::detail {

GzipStream::GzipStream(std::span<const std::uint8_t> compressed, std::string what) : what_(std::move(what)) {
  if (compressed.size() > UINT32_MAX) throw Error(ErrorKind::TooLarge, what_ + ": compressed input over 4 GiB");
  zs_.next_in = const_cast<Bytef*>(compressed.data());
  zs_.avail_in = static_cast<uInt>(compressed.size());
  if (inflateInit2(&zs_, 15 + 32) != Z_OK) throw Error(ErrorKind::Internal, what_ + ": zlib initialisation failed");
}

GzipStream::~GzipStream() { inflateEnd(&zs_); }

std::size_t GzipStream::read(std::uint8_t* out, std::size_t size) {
  std::size_t produced = 0;
  while (produced < size && !finished_) {
    const std::size_t want = std::min<std::size_t>(size - produced, 1u << 30);
    zs_.next_out = out + produced;
    zs_.avail_out = static_cast<uInt>(want);
    const int rc = inflate(&zs_, Z_NO_FLUSH);
    produced += want - zs_.avail_out;
    if (rc == Z_STREAM_END) {
      // Another member may follow; anything else after a member is corrupt input.
      if (zs_.avail_in == 0)
        finished_ = true;
      else if (inflateReset(&zs_) != Z_OK)
        throw Error(ErrorKind::Internal, what_ + ": zlib reset failed");
    } else if (rc == Z_BUF_ERROR && zs_.avail_in == 0) {
      throw Error(ErrorKind::InvalidInput, what_ + ": gzip stream is truncated");
    } else if (rc != Z_OK) {
      throw Error(ErrorKind::InvalidInput,
                  what_ + ": corrupt gzip stream (" + (zs_.msg ? zs_.msg : "zlib error " + std::to_string(rc)) + ")");
    }
  }
  return produced;
}

void GzipStream::expect_end() {
  std::uint8_t extra = 0;
  if (read(&extra, 1) != 0)
    throw Error(ErrorKind::InvalidInput, what_ + ": the gzip stream holds data after the image");
}

}  // namespace medmesh::volume::detail
