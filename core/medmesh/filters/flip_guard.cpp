#include "medmesh/filters/flip_guard.hpp"

#include <cstdint>
#include <vector>

#include "medmesh/parallel.hpp"

namespace medmesh::filters {

std::size_t revert_flipped_faces(const Positions& previous, const Triangles& faces, const Positions& reference_normals,
                                 Positions& current) {
  const auto m = static_cast<std::size_t>(faces.rows());
  std::vector<std::uint8_t> restored(static_cast<std::size_t>(current.rows()), 0), turned(m, 0);
  std::size_t total = 0;
  for (;;) {
    parallel_for(m, [&](std::size_t f) {
      const auto row = faces.row(static_cast<Eigen::Index>(f));
      const Vec3 a = current.row(row(0)), b = current.row(row(1)), c = current.row(row(2));
      const Vec3 reference = reference_normals.row(static_cast<Eigen::Index>(f));
      turned[f] = reference.squaredNorm() > 0.0 && (b - a).cross(c - a).dot(reference) <= 0.0;
    });
    std::size_t moved = 0;
    for (std::size_t f = 0; f < m; ++f) {
      if (!turned[f]) continue;
      for (int k = 0; k < 3; ++k) {
        const auto v = faces(static_cast<Eigen::Index>(f), k);
        if (restored[static_cast<std::size_t>(v)]) continue;
        restored[static_cast<std::size_t>(v)] = 1;
        current.row(v) = previous.row(v);
        ++moved;
      }
    }
    total += moved;
    if (moved == 0) return total;  // none turned, or every corner of the turned ones already restored
  }
}

}  // namespace medmesh::filters
