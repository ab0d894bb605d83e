#pragma once
// Enclosed volume and volume ratio result/reference (docs/algorithms.md, "Metrics"; the paper's Table 1, where
// every method must stay within [0.85, 1.02]); the sign of the signed volume checks orientation.
#include "medmesh/mesh.hpp"

namespace medmesh::metrics {

struct VolumeReport {
  double result_signed = 0, reference_signed = 0;          // mm³, (1/6) Σ x_a·(x_b × x_c)
  double result = 0, reference = 0;                        // |V|, mm³
  double ratio = 0;                                        // |V_result| / |V_reference|; 0 if the reference is flat
  bool result_outward = false, reference_outward = false;  // signed volume > 0
};

VolumeReport volume_ratio(const Mesh& result, const Mesh& reference);

}  // namespace medmesh::metrics
