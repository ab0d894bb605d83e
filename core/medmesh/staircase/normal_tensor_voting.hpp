#pragma once
// Normal voting tensor T_v = Σ μ_i n_i n_iᵀ over the 1-ring (the paper's eq. 1–2),
// μ_i = (A_i/A_max)·exp(−3‖c_i − v‖/σ), σ = largest ‖c_i − v‖ in the ring (after Kim et al. 2009;
// docs/algorithms.md, "Staircase detection"); normalised eigenvalue triples, k-means k = 3.
#include <array>
#include <cstdint>
#include <vector>

#include "medmesh/mesh.hpp"

namespace medmesh::staircase {

enum class VertexClass : std::uint8_t { Face = 0, Edge = 1, Corner = 2 };
const char* to_string(VertexClass c) noexcept;

struct TensorVotingParams {
  int kmeans_iterations = 50;  // Lloyd iterations; stops earlier once no label changes
};

struct TensorVoting {
  Positions eigenvalues;             // per vertex (λ1, λ2, λ3)/‖·‖, λ1 ≥ λ2 ≥ λ3 ≥ 0
  std::vector<VertexClass> classes;  // k-means cluster of each vertex
  std::array<Vec3, 3> centroids;     // final cluster centres, indexed by VertexClass
};

// `normals` are per-face unit normals (the unilateral-filtered ones in the pipeline). k-means
// starts at the prototypes face (1,0,0), edge (1,1,0)/√2, corner (1,1,1)/√3, so labels are
// deterministic; an empty cluster keeps its centre. Vertices without faces are Face.
TensorVoting normal_tensor_voting(const Mesh& mesh, const MeshTopology& topo, const Positions& normals,
                                  const TensorVotingParams& params = {});

inline bool is_feature(VertexClass c) { return c != VertexClass::Face; }

}  // namespace medmesh::staircase
