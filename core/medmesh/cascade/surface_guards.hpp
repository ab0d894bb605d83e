#pragma once
// Guards of the runtime cascade that the paper leaves out (docs/algorithms.md, "Cascade guards"): no face may end turned
// against its input normal, and a closed surface keeps its input volume (uniform normal offset).
#include "medmesh/mesh.hpp"

namespace medmesh::cascade {

// Faces whose normal now points against `input_normals` get their corners moved back to `previous`
// (a flip-free state), repeated until none is left. Returns the number of vertices restored.
std::size_t revert_flipped_faces(Mesh& mesh, const Positions& previous, const Positions& input_normals);

// Offsets every vertex by δ along its area-weighted normal, δ solved by Newton steps on the signed
// volume (dV/dδ ≈ area), so the mesh encloses `target_volume` again; open meshes are left alone.
// Returns δ in mm.
double restore_volume(Mesh& mesh, const MeshTopology& topo, double target_volume);

}  // namespace medmesh::cascade
