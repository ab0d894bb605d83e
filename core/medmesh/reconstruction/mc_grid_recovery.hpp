#pragma once
// Recovers the voxel grid and the binary mask behind a Marching Cubes mesh (docs/algorithms.md,
// "Mesh uploads: recovering the grid"), so a mesh upload can take the slice-aware reconstruction.
// MC of a binary mask puts every vertex on the midpoint of a grid edge between an inside and an
// outside voxel centre: in voxel coordinates one coordinate is half-integer and two are integers.
// The grid's axes come from the mesh's edge vectors (which are lattice vectors of that grid), its
// origin from one vertex, both refined by least squares over every vertex; the mask follows from
// crossing parity along one axis. The answer is accepted only when the recovered mask's MC vertex
// set is exactly the mesh's (every vertex on a crossing edge, as many crossing edges as vertices).
#include <cstdint>
#include <optional>
#include <string>

#include "medmesh/mask_volume.hpp"
#include "medmesh/mesh.hpp"

namespace medmesh::reconstruction {

struct GridRecoveryParams {
  // Largest distance of a vertex from its edge midpoint, in voxels along each axis: room for
  // float32 files and Draco quantisation (14 bits on a 250 mm mesh is 0.015 mm, 0.03 of a 0.5 mm
  // pixel) while half and whole voxel coordinates (0.5 apart) stay unambiguous.
  double tolerance_voxels = 0.125;
  std::uint64_t max_voxels = 400'000'000;  // the recovered grid, checked before allocating
};

struct GridRecovery {
  std::optional<MaskVolume> mask;  // labels 0/1, one empty voxel of margin; frame of the mesh
  std::string reason;              // why not, when mask is empty
};

// The mesh must be cleaned (no duplicate or unused vertices). Never throws on geometry it cannot
// explain: it says why in `reason` instead.
GridRecovery recover_marching_cubes_grid(const Mesh& mesh, const GridRecoveryParams& params = {});

}  // namespace medmesh::reconstruction
