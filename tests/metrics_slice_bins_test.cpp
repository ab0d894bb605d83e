// Error bins by height between kept slices and by orientation, on a result whose error is known:
// a sphere scaled by 1 % against itself is 0.1 mm off everywhere.
#include <gtest/gtest.h>

#include "medmesh/metrics/slice_error_bins.hpp"
#include "test_support.hpp"

namespace medmesh {
namespace {

TEST(SliceErrorBins, UniformOffsetShowsInEveryBin) {
  const Mesh reference = test::icosphere(10.0, 5);
  Mesh result = reference;
  result.vertices *= 1.01;  // 0.1 mm everywhere, up to the facets' chord error
  metrics::SliceGrid grid;
  grid.spacing_mm = 3.0;
  grid.origin_mm = 0.4;
  const metrics::SliceErrorBins bins = metrics::slice_error_bins(metrics::TriangleIndex(result), reference, grid);
  std::size_t total = 0;
  for (std::size_t b = 0; b < metrics::SliceErrorBins::kHeightBins; ++b) {
    EXPECT_NEAR(bins.height_mean[b], 0.1, 0.01) << b;
    total += bins.height_count[b];
  }
  EXPECT_EQ(total, reference.num_vertices());
  for (std::size_t b = 0; b < 4; ++b) EXPECT_NEAR(bins.orientation_mean[b], 0.1, 0.01) << b;
  EXPECT_GT(bins.orientation_count[3], 0u);  // the poles are caps
}

}  // namespace
}  // namespace medmesh
