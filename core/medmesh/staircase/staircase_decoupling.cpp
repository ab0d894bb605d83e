#include "medmesh/staircase/staircase_decoupling.hpp"

#include <algorithm>
#include <cmath>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::staircase {

std::vector<std::uint8_t> decouple_staircases(const MeshTopology& topo, const Positions& normals,
                                              const std::vector<VertexClass>& classes, const Vec3& direction,
                                              const DecouplingParams& params) {
  if (classes.size() != topo.vertex_faces.rows())
    throw Error(ErrorKind::InvalidArgument, "decoupling needs one class per vertex");
  if (!(std::abs(direction.norm() - 1.0) < 1e-6))
    throw Error(ErrorKind::InvalidArgument, "slice direction must be a unit vector");
  std::vector<std::uint8_t> staircase(classes.size(), 0);
  parallel_for(classes.size(), [&](std::size_t v) {
    if (!is_feature(classes[v])) return;
    int perpendicular = 0;
    double lo = 1.0, hi = 0.0;
    for (const auto f : topo.vertex_faces.row(v)) {
      const double theta = 1.0 - std::abs(normals.row(f).dot(direction));  // eq. 3
      if (theta < params.epsilon) ++perpendicular;
      lo = std::min(lo, theta);
      hi = std::max(hi, theta);
    }
    staircase[v] =
        perpendicular >= params.min_perpendicular || (perpendicular >= 1 && hi - lo >= params.orientation_change);
  });
  return staircase;
}

}  // namespace medmesh::staircase
