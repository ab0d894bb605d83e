#pragma once
// Triangle quality of the paper's Fig. 11 (docs/algorithms.md, "Metrics"): normalised radius ratio
// q = 2r/R = (b+c−a)(c+a−b)(a+b−c)/(abc) and shape measure q' = 4√3A/(a²+b²+c²), both in [0, 1].
#include <array>

#include "medmesh/mesh.hpp"

namespace medmesh::metrics {

// q of one triangle from its corners; 0 for degenerate (collinear or repeated) corners.
double radius_ratio(const Vec3& a, const Vec3& b, const Vec3& c);
// q' of one triangle; 0 for degenerate corners.
double shape_measure(const Vec3& a, const Vec3& b, const Vec3& c);

struct AspectRatioReport {
  std::array<double, 10> histogram_percent{};  // share of faces with q in [0.1k, 0.1(k+1)), q = 1 in the last
  double share_below_0_2 = 0;                  // fraction of faces with q < 0.2 ("high aspect ratio")
  double mean_q = 0;
  double min_q = 0;
  double mean_q_prime = 0;
};

AspectRatioReport aspect_ratio(const Mesh& mesh);

}  // namespace medmesh::metrics
