#pragma once
// uFND (the paper's §4.2.2): S_i = (n_i(H_T1), …, n_i(H_TL)) unilateral-filtered normals, each in a per-facet
// rotation-invariant frame R_i; defaults L = 8, T ∈ {0.2 … 0.9}, 3 its, raw normal first. The paper leaves the
// defaults and the frame open: docs/algorithms.md, "uFND descriptor".
#include <optional>
#include <vector>

#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"
#include "medmesh/regression/kmeans.hpp"

namespace medmesh::cascade {

enum class DescriptorFrame {
  NeighbourhoodTensor,  // option A: voted-normal tensor (GCN-Denoiser) over faces within radius
  SliceAware            // option B: e1 = mean descriptor normal, e2 = slice direction ⟂ e1
};

struct UfndParams {
  std::vector<double> thresholds{0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9};  // [proposal]
  int iterations = 3;       // per threshold, each started from the stage's input normals [proposal]
  bool include_raw = true;  // the stage's input normal as the first component
  DescriptorFrame frame = DescriptorFrame::SliceAware;
  double frame_radius_edges = 2.0;  // option A neighbourhood radius in mean edge lengths

  int dims() const { return 3 * (static_cast<int>(thresholds.size()) + (include_raw ? 1 : 0)); }
};

// Per-facet rotations R_i (columns e1 e2 e3, det +1, e1·n_i > 0) as 9 floats row-major per face.
using Frames = regression::Samples;

struct UfndDescriptors {
  regression::Samples features;  // faces × dims, every 3-vector rotated into its facet's frame (R_iᵀ s)
  Frames frames;                 // faces × 9
};

// What every facet's descriptor reads, computed once per mesh: the filter bank (the costly part),
// the centroids and areas of the tensor frame. Descriptors are then written block by block, so a
// caller that consumes them in blocks never holds the whole faces × dims matrix. Keeps references
// to `topo` and `face_normals`, which must outlive it.
class UfndInputs {
 public:
  // face_normals: the stage's input normals (unit rows). slice_direction is required for SliceAware.
  UfndInputs(const Mesh& mesh, const MeshTopology& topo, const Positions& face_normals, const UfndParams& params,
             const std::optional<Vec3>& slice_direction, const Progress& progress = {});
  // The descriptors of faces [first, first + count), as rows 0 .. count - 1 of `out` (resized).
  void describe(std::size_t first, std::size_t count, UfndDescriptors& out) const;

 private:
  const Positions& component(int k) const;  // the raw normal first, when included, then the bank

  const MeshTopology& topo_;
  const Positions& face_normals_;
  UfndParams params_;
  Vec3 slice_ = Vec3::Zero();
  std::vector<Positions> bank_;
  Positions centroids_;
  Eigen::VectorXd areas_;
  double falloff_ = 0.0;
};

// All faces' descriptors at once (training keeps them whole).
UfndDescriptors ufnd_descriptors(const Mesh& mesh, const MeshTopology& topo, const Positions& face_normals,
                                 const UfndParams& params, const std::optional<Vec3>& slice_direction,
                                 const Progress& progress = {});

// R_iᵀ n (into the frame) and R_i y (back to world), row by row.
regression::Samples to_frame(const Frames& frames, const Positions& world_normals);
Positions from_frame(const Frames& frames, const regression::Samples& frame_normals);

}  // namespace medmesh::cascade
