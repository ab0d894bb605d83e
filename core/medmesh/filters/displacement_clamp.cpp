// Per-vertex clamp of the displacement's components along the box axes.
#include "medmesh/filters/displacement_clamp.hpp"

#include <algorithm>
#include <atomic>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::filters {

std::size_t clamp_displacement(Mesh& mesh, const Positions& before, const DisplacementBox& box) {
  if (before.rows() != mesh.vertices.rows())
    throw Error(ErrorKind::InvalidArgument, "clamp_displacement: vertex counts differ");
  if (!(box.half_extent_mm.minCoeff() >= 0) || !box.half_extent_mm.allFinite())
    throw Error(ErrorKind::InvalidArgument, "clamp_displacement: half extents must be finite and >= 0");
  std::atomic<std::size_t> moved{0};
  parallel_for(mesh.num_vertices(), [&](std::size_t v) {
    const auto i = static_cast<Eigen::Index>(v);
    const Vec3 origin = before.row(i).transpose();
    const Vec3 d = mesh.vertices.row(i).transpose() - origin;
    Vec3 clamped = Vec3::Zero();
    bool changed = false;
    for (int a = 0; a < 3; ++a) {
      const double c = d.dot(box.axes[static_cast<std::size_t>(a)]);
      const double k = std::clamp(c, -box.half_extent_mm[a], box.half_extent_mm[a]);
      changed |= k != c;
      clamped += k * box.axes[static_cast<std::size_t>(a)];
    }
    if (changed) {
      mesh.vertices.row(i) = (origin + clamped).transpose();
      moved.fetch_add(1, std::memory_order_relaxed);
    }
  });
  return moved.load();
}

}  // namespace medmesh::filters
