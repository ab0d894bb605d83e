// Volume ratio (docs/algorithms.md, "Metrics"; the paper's Table 1): |V_result| / |V_reference| with
// V = (1/6) Σ x_a·(x_b × x_c); a negative V flags an inward-oriented (flipped) mesh.
#include "medmesh/metrics/volume_ratio.hpp"

#include <cmath>

namespace medmesh::metrics {

VolumeReport volume_ratio(const Mesh& result, const Mesh& reference) {
  VolumeReport v;
  v.result_signed = signed_volume(result);
  v.reference_signed = signed_volume(reference);
  v.result = std::abs(v.result_signed);
  v.reference = std::abs(v.reference_signed);
  v.ratio = v.reference > 0 ? v.result / v.reference : 0.0;
  v.result_outward = v.result_signed > 0;
  v.reference_outward = v.reference_signed > 0;
  return v;
}

}  // namespace medmesh::metrics
