#pragma once
// HC-Laplacian (Vollmer, Mencl, Müller 1999): p = W q, b = p − (α o + (1−α) q), p ← p − (β b +
// (1−β) W b); defaults α = 0, β = 0.2, 40 iterations, the paper's portal-vein setting
// (docs/algorithms.md, "Comparison filters").
#include <span>
#include <string_view>

#include "medmesh/filters/laplacian_weights.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::filters {

struct HcParams {
  int iterations = 40;
  double alpha = 0.0;  // pull towards the original positions o
  double beta = 0.2;   // own share of the push-back; the neighbours' mean gets 1 − β
  LaplacianWeighting weighting = LaplacianWeighting::Uniform;
  CotangentParams cot;
  bool fix_boundary = true;
};

// Uniform weights are Vollmer's original. With cotangent weights on Marching Cubes meshes the
// method diverges: see hc_smoothing.cpp and tests/filters_hc_test.cpp for the measurement.
// step_weights as in laplacian_smoothing scale each vertex's displacement of an iteration.
void hc_smoothing(Mesh& mesh, const MeshTopology& topo, const HcParams& params,
                  std::span<const double> step_weights = {}, const Progress& progress = {},
                  std::string_view stage = "hc");

}  // namespace medmesh::filters
