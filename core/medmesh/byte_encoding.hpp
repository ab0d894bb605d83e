#pragma once
// Byte digests and text encodings through OpenSSL: model checksums and matrices, ETags, the
// viewer's CSP hash.
#include <string>
#include <string_view>

namespace medmesh {

std::string sha256_digest(std::string_view bytes);  // the 32 raw bytes
std::string to_hex(std::string_view bytes);         // lower-case, two digits per byte
std::string to_base64(std::string_view bytes);      // RFC 4648, padded, no line breaks

}  // namespace medmesh
