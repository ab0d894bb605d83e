// Slice diagnostics on answers known in advance: a sphere scaled by 1 % against itself is 0.1 mm
// off in every height and orientation bin; the Marching Cubes surface of a mask keeps every
// interior pixel centre on its side, and the same surface moved by two pixels does not.
#include <gtest/gtest.h>

#include "medmesh/metrics/slice_consistency.hpp"
#include "medmesh/metrics/slice_error_bins.hpp"
#include "medmesh/volume/marching_cubes.hpp"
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

TEST(SliceConsistency, MarchingCubesKeepsEveryPixelMovedSurfaceDoesNot) {
  MaskVolume mask;
  mask.dims = {40, 40, 10};
  mask.voxel_to_world = Eigen::Vector4d(0.5, 0.5, 2.0, 1).asDiagonal();
  mask.labels.resize(mask.num_voxels());
  for (std::int64_t k = 0; k < 10; ++k)
    for (std::int64_t j = 0; j < 40; ++j)
      for (std::int64_t i = 0; i < 40; ++i)
        mask.labels[mask.index(i, j, k)] = Vec3(0.5 * i - 10, 0.5 * j - 10, 2.0 * k - 9).norm() < 7.5;
  const Mesh mc = volume::marching_cubes(mask);
  const metrics::SliceConsistency good = metrics::slice_consistency(metrics::TriangleIndex(mc), mc, mask);
  EXPECT_EQ(good.interior_pixels + good.boundary_pixels, mask.num_voxels());
  EXPECT_GT(good.interior_pixels, 10000u);
  EXPECT_EQ(good.interior_wrong, 0u);
  EXPECT_EQ(good.boundary_agree, good.boundary_pixels);  // MC at 0.5 separates every pixel centre
  Mesh moved = mc;
  moved.vertices.col(0).array() += 1.0;  // two pixels along x
  const metrics::SliceConsistency bad = metrics::slice_consistency(metrics::TriangleIndex(moved), moved, mask);
  EXPECT_GT(bad.interior_wrong, 100u);
}

}  // namespace
}  // namespace medmesh
