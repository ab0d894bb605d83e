#pragma once
// Slice-direction estimate on the Gauss sphere (the paper's §4.1 after Moench et al. 2011;
// docs/algorithms.md, "Staircase detection"): density radius r = 0.1, region growing, candidates scored by
// eq. 3 θ_f = 1 − |n_f·n_p| < ε (ε = 0.03), ±n merged.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "medmesh/mesh.hpp"
#include "medmesh/staircase/normal_tensor_voting.hpp"

namespace medmesh::staircase {

// ε of eq. 3: a facet is "almost perpendicular" to the slice axis when 1 − |n·d| < ε (≈ 14°).
inline constexpr double kPerpendicularEpsilon = 0.03;

struct SliceDirectionParams {
  double density_radius = 0.1;    // r, Euclidean on the unit sphere [paper]
  double density_fraction = 0.1;  // samples below this share of the largest density are dropped
  double epsilon = kPerpendicularEpsilon;
  std::size_t max_samples = 5000;  // deterministic stride subsample for density and clustering (cost ∝ samples²)
  int refinement_iterations = 3;   // principal axis of the perpendicular facets, re-selected each time
  // Confidence = separation × support. Separation: the best axis must beat every candidate more
  // than min_separation_deg away. Support: share of all facets that are perpendicular feature facets
  // (tread rims), ramped from min_tread_share to full_tread_share. Measured: isotropic MC meshes of
  // the 20 real masks 0.2-3.2 %, their 1.5 mm-slice masks 8.9-13.6 %, phantoms with k >= 3 ~20-30 %.
  double min_separation_deg = 30.0;
  double min_tread_share = 0.02;
  double full_tread_share = 0.08;
};

struct SliceDirectionEstimate {
  Vec3 direction = Vec3::UnitZ();       // unit, sign chosen with a non-negative largest component
  double confidence = 0.0;              // [0, 1]; 0 without feature facets
  std::size_t feature_faces = 0;        // |F_e|
  std::size_t candidates = 0;           // distinct cluster centres scored
  std::size_t perpendicular_faces = 0;  // #{f ∈ F_e : θ_f < ε} for the chosen direction
  std::size_t runner_up_faces = 0;      // same for the best candidate ≥ min_separation_deg away
};

// F_e: faces incident to at least one feature (edge or corner) vertex, ascending.
std::vector<std::int32_t> feature_faces(const MeshTopology& topo, const std::vector<VertexClass>& classes);

// `normals` are the filtered unit face normals; only rows listed in `faces` take part.
SliceDirectionEstimate estimate_slice_direction(const Positions& normals, std::span<const std::int32_t> faces,
                                                const SliceDirectionParams& params = {});

}  // namespace medmesh::staircase
