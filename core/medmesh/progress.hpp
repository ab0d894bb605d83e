#pragma once
// Progress reporting with cooperative cancellation: every long stage calls report(); a callback
// returning false (deadline passed, client gone, job deleted) makes report() throw Cancelled.
#include <functional>
#include <string_view>

#include "medmesh/error.hpp"

namespace medmesh {

class Progress {
 public:
  using Callback = std::function<bool(std::string_view stage, double fraction)>;
  Progress() = default;
  explicit Progress(Callback callback) : callback_(std::move(callback)) {}

  void report(std::string_view stage, double fraction) const {
    if (callback_ && !callback_(stage, fraction))
      throw Error(ErrorKind::Cancelled, std::string("cancelled during ") + std::string(stage));
  }

 private:
  Callback callback_;
};

}  // namespace medmesh
