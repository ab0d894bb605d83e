#pragma once
// Flipped triangles (docs/algorithms.md, "Metrics"): faces whose normal turned by more than 90° between
// the input and the result of a filter that keeps connectivity, n_f(result)·n_f(input) < 0.
#include <cstddef>

#include "medmesh/mesh.hpp"

namespace medmesh::metrics {

// Throws InvalidArgument unless both meshes have identical face arrays.
std::size_t count_flipped_faces(const Mesh& result, const Mesh& input);

}  // namespace medmesh::metrics
