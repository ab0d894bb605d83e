#pragma once
// Flip guard, not in the Wei et al. paper (docs/algorithms.md, "Cascade guards"): after a smoothing
// or normal-driven step, a face turned by 90° or more against its reference normal has its corners
// moved back to their previous positions, repeated until no face is left turned.
#include <cstddef>

#include "medmesh/mesh.hpp"

namespace medmesh::filters {

// `current` and `previous` are positions of the same mesh (`faces`); `reference_normals` one row per
// face (any length; a zero row never counts as turned). A face counts as turned when its current
// normal has a non-positive dot product with its reference, so a face that collapsed is restored too.
// Each vertex is restored at most once, so the loop ends. Returns how many vertices were restored.
std::size_t revert_flipped_faces(const Positions& previous, const Triangles& faces, const Positions& reference_normals,
                                 Positions& current);

}  // namespace medmesh::filters
