#pragma once
// One exception type for every failure core/ reports to a caller. The kind maps onto the
// service's HTTP status (400/413/415/422/500; Cancelled is 504, or 410 for a cancelled job) and the CLI's exit line.
#include <stdexcept>
#include <string>

namespace medmesh {

enum class ErrorKind {
  InvalidInput,       // malformed, truncated or lying bytes (HTTP 400)
  TooLarge,           // over a configured limit, decided before allocating (HTTP 413)
  UnsupportedFormat,  // not a format or type we read (HTTP 415)
  Unusable,           // decodes fine but cannot be processed: empty mask, no faces (HTTP 422)
  InvalidArgument,    // absurd parameter from the caller (HTTP 400)
  Cancelled,          // progress callback asked to stop (deadline, client gone, job deleted)
  Internal            // a bug or an environment failure (HTTP 500)
};

class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  ErrorKind kind() const noexcept { return kind_; }

 private:
  ErrorKind kind_;
};

const char* to_string(ErrorKind kind) noexcept;

// Throws Error(ErrorKind::InvalidArgument, message) unless `condition` holds.
inline void require_argument(bool condition, const std::string& message) {
  if (!condition) throw Error(ErrorKind::InvalidArgument, message);
}

}  // namespace medmesh
