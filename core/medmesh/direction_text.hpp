#pragma once
// The one grammar for a direction given as text (CLI --slice-direction, the service's
// slice_direction): "x", "y", "z", or three finite numbers "X,Y,Z", not all zero.
#include <optional>
#include <string_view>

#include "medmesh/mesh.hpp"

namespace medmesh {

// The unit vector, or nullopt when the text is not in the grammar (callers name their parameter
// in the error).
std::optional<Vec3> parse_direction(std::string_view text);

}  // namespace medmesh
