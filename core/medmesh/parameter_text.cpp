#include "medmesh/parameter_text.hpp"

#include <charconv>
#include <cmath>

namespace medmesh {

std::optional<double> parse_number(std::string_view text) {
  double value = 0.0;
  const auto [next, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || next != text.data() + text.size() || !std::isfinite(value)) return std::nullopt;
  return value;
}

std::optional<Vec3> parse_direction(std::string_view text) {
  if (text == "x") return Vec3::UnitX();
  if (text == "y") return Vec3::UnitY();
  if (text == "z") return Vec3::UnitZ();
  Vec3 v;
  const char* p = text.data();
  const char* end = text.data() + text.size();
  for (int k = 0; k < 3; ++k) {
    if (k > 0) {
      if (p == end || *p != ',') return std::nullopt;
      ++p;
    }
    const auto [next, ec] = std::from_chars(p, end, v[k]);
    if (ec != std::errc() || !std::isfinite(v[k])) return std::nullopt;
    p = next;
  }
  if (p != end || v.norm() < 1e-12) return std::nullopt;
  return v.normalized();
}

}  // namespace medmesh
