#pragma once
// Does a surface agree with the mask it was reconstructed from? Every kept-slice pixel centre
// whose four in-plane neighbours share its label must lie on its own side (inside for non-zero
// voxels); on label-boundary pixels the true surface may cross the pixel (partial volume), so
// there only the share that agrees is reported, to compare with the reference's share.
#include <cstddef>

#include <nlohmann/json.hpp>

#include "medmesh/mask_volume.hpp"
#include "medmesh/metrics/triangle_index.hpp"

namespace medmesh::metrics {

struct SliceConsistency {
  std::size_t interior_pixels = 0;  // not on the label boundary
  std::size_t interior_wrong = 0;   // of those, on the wrong side of the surface
  std::size_t boundary_pixels = 0;
  std::size_t boundary_agree = 0;  // of those, on the side their label says
};

// `surface` must index a closed, outward surface in the mask's world frame. Non-zero voxels are
// inside. Pixels outside the surface's bounding box (plus one voxel) count as outside without a query.
SliceConsistency slice_consistency(const TriangleIndex& surface, const Mesh& mesh, const MaskVolume& mask);

nlohmann::json to_json(const SliceConsistency& c);

}  // namespace medmesh::metrics
