#pragma once
// Volume restoration, not in the Wei et al. paper (docs/algorithms.md, "Cascade guards"): vertices
// move along the volume gradient by δ·w_v until the closed mesh encloses the target volume again
// (Newton steps on δ, up to 8, relative tolerance 1e-9); w_v = 1 unless weights are given.
#include <span>

#include "medmesh/mesh.hpp"

namespace medmesh::filters {

// `weights`: one per vertex (e.g. the staircase Laplacian's λ_v, so only the vertices it moved move
// back), or empty for a uniform offset. Open meshes (any boundary vertex in `topo`) and non-positive
// targets are left alone. Returns δ, the offset in mm of a vertex with weight 1.
double restore_volume(Mesh& mesh, const MeshTopology& topo, double target_volume, std::span<const double> weights = {});

}  // namespace medmesh::filters
