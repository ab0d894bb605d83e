#pragma once
// Staircase-vertex identification, the paper's §4.1: unilateral normal filter (T = 0.6, 6 its), tensor voting +
// k-means, slice direction (known axis preferred, else estimated), decoupling; added (not in the paper): creases
// across the slices. Choices the paper leaves open: docs/algorithms.md, "Staircase detection".
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "medmesh/filters/unilateral_normal_filter.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"
#include "medmesh/staircase/normal_tensor_voting.hpp"
#include "medmesh/staircase/slice_crease_detection.hpp"
#include "medmesh/staircase/slice_direction_estimation.hpp"
#include "medmesh/staircase/staircase_decoupling.hpp"

namespace medmesh::staircase {

struct StaircaseParams {
  filters::UnilateralNormalParams normal_filter{.threshold = 0.6, .iterations = 6};  // [paper]
  TensorVotingParams voting;
  SliceDirectionParams direction;
  DecouplingParams decoupling;
  SliceCreaseParams creases;  // not in the paper: real features the 1-ring tensor misses
  // The axis to use (the user's); else Mesh::slice_direction; else the estimate.
  std::optional<Vec3> slice_direction;
  bool force_estimate = false;  // estimate even when an axis is known
};

// For callers that use only StaircaseDetection::staircase (the staircase Laplacian, the cascade,
// training): the crease pass, about half of detection, labels real features and changes no flag.
StaircaseParams staircase_flags_only(StaircaseParams params);

enum class VertexLabel : std::uint8_t { Other = 0, Staircase = 1, RealFeature = 2 };

struct StaircaseDetection {
  Positions filtered_normals;  // per face, unit
  TensorVoting voting;
  std::vector<std::uint8_t> staircase;   // 1 per staircase vertex
  std::vector<std::uint8_t> crease;      // 1 per vertex on a crease across the slices (slice_crease_detection)
  Vec3 slice_direction = Vec3::UnitZ();  // unit, world
  bool estimated = false;                // false when a known axis was used
  double confidence = 1.0;               // estimate's confidence; 1 for a known axis
  SliceDirectionEstimate estimate;       // filled when estimated

  std::size_t count(VertexClass c) const;
  std::size_t staircase_count() const;
  std::size_t crease_count() const;
  // Staircase wins; else a feature of the paper's tensor voting or a crease is a real feature.
  VertexLabel label(std::size_t v) const;
};

// Throws Unusable for a mesh without faces, InvalidArgument for a zero slice direction.
StaircaseDetection detect_staircases(const Mesh& mesh, const MeshTopology& topo, const StaircaseParams& params = {},
                                     const Progress& progress = {});

}  // namespace medmesh::staircase
