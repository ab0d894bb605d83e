#pragma once
// Real creases across the slices (not in the paper): the paper's eq. 1–2 voting tensor over the faces within
// 3 edges, a crease where λ2/λ1 ≥ tan²(φ/2) for a dihedral φ ≥ 35° and its axis e3 within 45° of the slice
// axis.
#include <cstdint>
#include <span>
#include <vector>

#include "medmesh/mesh.hpp"

namespace medmesh::staircase {

// Why a wider tensor: on a 1 mm grid Marching Cubes turns a 60-80° crease running across the slices
// into 45° pixel turns that the unilateral filter (T = 0.6 < cos 45°) blends, so the 1-ring tensor of
// eq. 1 sees a plane there. Over a few rings the two sides reappear. Why the axis test: a stair
// step is an edge lying in a slice plane (treads face ±d), so its axis e3 is ⟂ d; an edge along d
// is shape, which the slicing leaves intact.
struct SliceCreaseParams {
  bool enabled = true;
  int hops = 3;                      // faces incident to the vertices within this many edges of v
  double min_dihedral_deg = 35.0;    // two equal sides at φ give λ2/λ1 = tan²(φ/2)
  double max_axis_angle_deg = 45.0;  // between the crease axis e3 and the slice direction
};

// 1 for vertices on a crease across the slices. `normals` are unit face normals (the filtered ones
// in the pipeline), `direction` the unit slice axis; weights μ_i = (A_i/A_max)·exp(−3‖c_i − v‖/σ) as in
// normal_tensor_voting, σ the largest ‖c_i − v‖ of the neighbourhood. Vertices flagged in `skip`
// (empty: none; the pipeline passes its staircase vertices, already decided) stay 0, as do all when
// disabled.
std::vector<std::uint8_t> detect_slice_creases(const Mesh& mesh, const MeshTopology& topo, const Positions& normals,
                                               const Vec3& direction, std::span<const std::uint8_t> skip = {},
                                               const SliceCreaseParams& params = {});

}  // namespace medmesh::staircase
