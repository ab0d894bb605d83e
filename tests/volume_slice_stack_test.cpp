// The slice prior's features of the in-plane context (slice_prior.hpp): the cosine between the two
// kept slices' distance gradients, and each slice's window mean about its value, on contours whose
// answers are known: half-planes (linear distances) turned by 0 or 90 degrees, and a disc (a cone)
// whose expected values come from brute-force distances between pixel centres.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "medmesh/reconstruction/slice_aware_surface.hpp"
#include "medmesh/volume/slice_stack.hpp"

namespace medmesh::volume {
namespace {

constexpr std::int64_t kSide = 40;
constexpr double kSliceMm = 4.0;  // 1 mm pixels: the window is 5 pixels wide

// Four kept slices of `pixel_mm` pixels (`row_pixel_mm` along j, default square), `slice_mm` apart;
// slice k holds the pixels (i, j) where inside(k, i, j).
MaskVolume slices(const std::function<bool(int, std::int64_t, std::int64_t)>& inside, double pixel_mm = 1.0,
                  double slice_mm = kSliceMm, double row_pixel_mm = 0.0) {
  MaskVolume v;
  v.dims = {kSide, kSide, 4};
  v.voxel_to_world.topLeftCorner<3, 3>() =
      Eigen::Vector3d(pixel_mm, row_pixel_mm > 0 ? row_pixel_mm : pixel_mm, slice_mm).asDiagonal();
  v.labels.assign(v.num_voxels(), 0);
  for (int k = 0; k < 4; ++k)
    for (std::int64_t j = 0; j < kSide; ++j)
      for (std::int64_t i = 0; i < kSide; ++i)
        if (inside(k, i, j)) v.labels[v.index(i, j, k)] = 1;
  return v;
}

// The context features (cosine, window offsets of the slices below and above) of the sample half-way
// between kept slices 1 and 2 at pixel (i, j) of the source grid (two slices on either side, so the
// cubic of identical slices is their value).
Eigen::Vector3f context_features(const MaskVolume& volume, std::int64_t i, std::int64_t j) {
  const double slice_mm = volume.spacing()[2];
  ShapeInterpolationParams params = reconstruction::SliceAwareParams{}.interpolation;
  const SliceStack stack(volume, params, true);
  const std::int64_t u = i - stack.origin()[stack.row_axis()], v = j - stack.origin()[stack.column_axis()];
  const double c = 1.5 - double(stack.origin()[stack.slice_axis()]);  // the crop adds slices below
  std::vector<float> row(static_cast<std::size_t>(stack.geometry().dims[stack.row_axis()]));
  stack.interpolate_row(c, v, row.data());
  PriorRowSamples samples;
  stack.prior_samples(c, v, row.data(), slice_mm, samples);
  for (std::size_t s = 0; s < samples.pixels.size(); ++s)
    if (samples.pixels[s] == u) return samples.features.row(static_cast<Eigen::Index>(s)).segment<3>(11).transpose();
  ADD_FAILURE() << "pixel (" << i << ", " << j << ") is not in the prior's band";
  return Eigen::Vector3f::Constant(NAN);
}

TEST(SliceStackFeatures, GradientCosineIsOneForAContourThatStaysAndZeroForOneThatTurns) {
  const auto left = [](int, std::int64_t i, std::int64_t) { return i < 20; };
  const auto turned = [](int k, std::int64_t i, std::int64_t j) { return k <= 1 ? i < 20 : j < 20; };
  EXPECT_NEAR(context_features(slices(left), 18, 17)[0], 1.0f, 1e-6f);
  EXPECT_NEAR(context_features(slices(turned), 18, 17)[0], 0.0f, 1e-6f);
}

TEST(SliceStackFeatures, GradientCosineIsTheWorldAngleOnNonSquarePixels) {
  // Pixels 1 mm along i and 2 mm along j. Slices 0-1: inside x < 20 mm (gradient along x); slices
  // 2-3: inside x < y, the world diagonal (gradient along (1, -1) / √2). The world angle is 45°;
  // differences in pixel units would see the diagonal as i = 2j and give cos 63° = 0.45.
  const auto turned = [](int k, std::int64_t i, std::int64_t j) {
    const double x = double(i), y = 2.0 * double(j);
    return k <= 1 ? x < 20.0 : x < y;
  };
  EXPECT_NEAR(context_features(slices(turned, 1.0, kSliceMm, 2.0), 22, 14)[0], std::sqrt(0.5f), 0.05f);
}

TEST(SliceStackFeatures, WindowOffsetVanishesOnALinearDistanceAndIsNegativeOnACone) {
  // Inside a half-plane, three pixels deep: the window's values 5, 4, 3, 2, 1 mm average to the centre's.
  const auto left = [](int, std::int64_t i, std::int64_t) { return i < 20; };
  const Eigen::Vector3f flat = context_features(slices(left), 17, 20);
  EXPECT_NEAR(flat[1], 0.0f, 1e-6f);
  EXPECT_NEAR(flat[2], 0.0f, 1e-6f);
  // A disc of radius 6 pixels: the distance falls off like a cone from its centre, so a window's
  // mean lies below its centre value. At pixel (19, 17), 3.61 mm deep, the exact pixel-centre
  // distances over the 5 x 5 window average 0.41 mm less: -0.101 slice spacings.
  const auto disc = [](int, std::int64_t i, std::int64_t j) {
    return std::hypot(double(i) + 0.5 - 20.0, double(j) + 0.5 - 20.0) < 6.0;
  };
  const Eigen::Vector3f cone = context_features(slices(disc), 19, 17);
  EXPECT_NEAR(cone[1], -0.1014f, 2e-3f);
  EXPECT_FLOAT_EQ(cone[1], cone[2]);  // the same disc on both slices
}

TEST(SliceStackFeatures, WindowDoesNotChangeWithSpacingNoiseAtHalfPixelRatios) {
  // Slices 5 pixels apart: a window radius of 2.5 pixels, rounded down to 2 (offset -0.081 slice
  // spacings here; a radius of 3 gives -0.179). A grid recovered from a mesh's vertices carries
  // relative noise near 1e-9 and must get the mask's window.
  const auto disc = [](int, std::int64_t i, std::int64_t j) {
    return std::hypot(double(i) + 0.5 - 20.0, double(j) + 0.5 - 20.0) < 6.0;
  };
  const float exact = context_features(slices(disc, 0.5, 2.5), 19, 17)[1];
  const float noisy = context_features(slices(disc, 0.5 * (1 + 1e-9), 2.5 * (1 - 1e-9)), 19, 17)[1];
  const float other_noise = context_features(slices(disc, 0.5 * (1 - 1e-9), 2.5 * (1 + 1e-9)), 19, 17)[1];
  EXPECT_NEAR(exact, -0.0812f, 2e-3f);
  EXPECT_NEAR(noisy, exact, 1e-5f);
  EXPECT_NEAR(other_noise, exact, 1e-5f);
}

}  // namespace
}  // namespace medmesh::volume
