// Slice consistency: one inside test (ray parity, TriangleIndex::encloses) per pixel centre of
// every slice of the mask, in parallel; pixels outside the surface's bounding box need none.
#include "medmesh/metrics/slice_consistency.hpp"

#include <atomic>

#include "medmesh/parallel.hpp"

namespace medmesh::metrics {

SliceConsistency slice_consistency(const TriangleIndex& surface, const Mesh& mesh, const MaskVolume& mask) {
  const int axis = mask.slice_axis(), a = (axis + 1) % 3, b = (axis + 2) % 3;
  const Eigen::AlignedBox3d box(mesh.vertices.colwise().minCoeff().transpose(),
                                mesh.vertices.colwise().maxCoeff().transpose());
  const double margin = mask.spacing().maxCoeff();
  const Eigen::AlignedBox3d near_box(box.min() - Vec3::Constant(margin), box.max() + Vec3::Constant(margin));
  std::atomic<std::size_t> interior{0}, wrong{0}, boundary{0}, agree{0};
  const auto slices = static_cast<std::size_t>(mask.dims[axis]);
  parallel_for(
      slices,
      [&](std::size_t k) {
        std::size_t n_interior = 0, n_wrong = 0, n_boundary = 0, n_agree = 0;
        std::array<std::int64_t, 3> idx{};
        idx[axis] = static_cast<std::int64_t>(k);
        const auto label_at = [&](std::int64_t u, std::int64_t v) {
          std::array<std::int64_t, 3> i = idx;
          i[a] = u;
          i[b] = v;
          if (u < 0 || v < 0 || u >= mask.dims[a] || v >= mask.dims[b]) return 0;
          return mask.at(i[0], i[1], i[2]) != 0 ? 1 : 0;
        };
        for (std::int64_t v = 0; v < mask.dims[b]; ++v)
          for (std::int64_t u = 0; u < mask.dims[a]; ++u) {
            const int l = label_at(u, v);
            const bool on_boundary = label_at(u - 1, v) != l || label_at(u + 1, v) != l || label_at(u, v - 1) != l ||
                                     label_at(u, v + 1) != l;
            idx[a] = u;
            idx[b] = v;
            const Vec3 p =
                (mask.voxel_to_world * Eigen::Vector4d(double(idx[0]), double(idx[1]), double(idx[2]), 1)).head<3>();
            const bool inside = near_box.contains(p) && surface.encloses(p);
            if (on_boundary) {
              ++n_boundary;
              n_agree += inside == (l != 0);
            } else {
              ++n_interior;
              n_wrong += inside != (l != 0);
            }
          }
        interior += n_interior;
        wrong += n_wrong;
        boundary += n_boundary;
        agree += n_agree;
      },
      1);
  return {interior.load(), wrong.load(), boundary.load(), agree.load()};
}

nlohmann::json to_json(const SliceConsistency& c) {
  return {{"interior_pixels", c.interior_pixels},
          {"interior_wrong", c.interior_wrong},
          {"boundary_pixels", c.boundary_pixels},
          {"boundary_agree", c.boundary_agree},
          {"boundary_agree_share", c.boundary_pixels ? double(c.boundary_agree) / double(c.boundary_pixels) : 1.0}};
}

}  // namespace medmesh::metrics
