#pragma once
// Self-intersecting face pairs (docs/algorithms.md, "Metrics") with CGAL Polygon_mesh_processing::
// self_intersections on exact predicates; capped at 5M faces and 1M reported pairs by default.
#include <cstddef>

#include "medmesh/mesh.hpp"

namespace medmesh::metrics {

struct SelfIntersectionParams {
  std::size_t max_faces = 5'000'000;  // larger meshes are not tested at all (skipped = true)
  std::size_t max_pairs = 1'000'000;  // stop counting there (capped = true)
};

struct SelfIntersectionReport {
  std::size_t pairs = 0;             // intersecting face pairs (pairs sharing a vertex or edge
                                     // count only when they overlap beyond what they share)
  bool skipped = false;              // mesh above max_faces: pairs is meaningless
  bool capped = false;               // the count reached max_pairs and stopped
  std::size_t faces_not_tested = 0;  // non-manifold faces a halfedge mesh could not hold
};

SelfIntersectionReport self_intersections(const Mesh& mesh, const SelfIntersectionParams& params = {});

}  // namespace medmesh::metrics
