#pragma once
// Repairs what Marching Cubes and mesh files commonly carry before any filter runs: duplicate
// vertices, degenerate and duplicate faces, inconsistent or inward orientation.
#include <cstddef>

#include "medmesh/mesh.hpp"

namespace medmesh::topology {

struct CleaningParams {
  double merge_tolerance = 1e-9;  // relative to the bounding-box diagonal
  bool orient_outward = true;     // flip components whose signed volume is negative
  bool remove_unreferenced = true;
};

struct CleaningReport {
  std::size_t merged_vertices = 0;
  std::size_t removed_degenerate_faces = 0;
  std::size_t removed_duplicate_faces = 0;
  std::size_t removed_unreferenced_vertices = 0;
  std::size_t flipped_faces = 0;          // to make orientation consistent and outward
  std::size_t non_manifold_edges = 0;     // edges with more than two faces
  std::size_t non_manifold_vertices = 0;  // vertices whose faces form more than one fan
  std::size_t boundary_edges = 0;
  std::size_t components = 0;
  bool closed = false;     // no boundary and no non-manifold edge
  bool orientable = true;  // false when a component cannot be oriented consistently
};

CleaningReport clean_mesh(Mesh& mesh, const CleaningParams& params = {});

// Reports what clean_mesh (default params) would do and the topology of its result, without
// changing the mesh (raw STL soups would otherwise show every edge as boundary).
CleaningReport inspect_mesh(const Mesh& mesh);

}  // namespace medmesh::topology
