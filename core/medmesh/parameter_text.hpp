#pragma once
// The one grammar for parameter values given as text (CLI flags, the service's query parameters):
// a number is the whole text as one finite decimal (std::from_chars: no spaces, no "+", no "inf");
// a direction is "x", "y", "z", or three such numbers "X,Y,Z", not all zero.
#include <optional>
#include <string_view>

#include "medmesh/mesh.hpp"

namespace medmesh {

// The value, or nullopt when the text is not exactly one finite number (callers name their
// parameter in the error).
std::optional<double> parse_number(std::string_view text);

// The unit vector, or nullopt when the text is not in the grammar.
std::optional<Vec3> parse_direction(std::string_view text);

}  // namespace medmesh
