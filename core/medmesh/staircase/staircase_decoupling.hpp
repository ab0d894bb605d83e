#pragma once
// Staircases vs real features (the paper's §4.1, eq. 3): a feature vertex with ≥ 2 facets perpendicular to
// the slice axis (θ_f < ε, eq. 3), or with 1 and an orientation change max θ − min θ ≥ 0.7, is a staircase.
#include <cstdint>
#include <vector>

#include "medmesh/mesh.hpp"
#include "medmesh/staircase/normal_tensor_voting.hpp"
#include "medmesh/staircase/slice_direction_estimation.hpp"

namespace medmesh::staircase {

struct DecouplingParams {
  double epsilon = kPerpendicularEpsilon;  // θ_f < ε: facet perpendicular to the slice axis
  int min_perpendicular = 2;               // this many perpendicular facets decide alone
  double orientation_change = 0.7;         // test for a vertex with exactly one [paper]
};

// 1 for staircase vertices, 0 otherwise; only feature (edge/corner) vertices can be staircases.
// `normals` are the filtered unit face normals, `direction` the unit slice axis.
std::vector<std::uint8_t> decouple_staircases(const MeshTopology& topo, const Positions& normals,
                                              const std::vector<VertexClass>& classes, const Vec3& direction,
                                              const DecouplingParams& params = {});

}  // namespace medmesh::staircase
