#include "medmesh/error.hpp"

namespace medmesh {

const char* to_string(ErrorKind kind) noexcept {
  switch (kind) {
    case ErrorKind::InvalidInput: return "invalid input";
    case ErrorKind::TooLarge: return "too large";
    case ErrorKind::UnsupportedFormat: return "unsupported format";
    case ErrorKind::Unusable: return "unusable input";
    case ErrorKind::InvalidArgument: return "invalid argument";
    case ErrorKind::Cancelled: return "cancelled";
    case ErrorKind::Internal: return "internal error";
  }
  return "unknown error";
}

}  // namespace medmesh
