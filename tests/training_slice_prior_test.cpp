// The learned slice prior: trained on thick-slice balls it brings the surface of an unseen ball
// closer to the analytic sphere, it never moves the kept slices, and bad training pairs are refused.
#include <gtest/gtest.h>

#include <cmath>

#include "medmesh/error.hpp"
#include "medmesh/reconstruction/slice_aware_surface.hpp"
#include "medmesh/training/train_slice_prior.hpp"
#include "medmesh/volume/shape_interpolation.hpp"
#include "test_support.hpp"

namespace medmesh::training {
namespace {

// A ball on a grid of 1 mm pixels and `slice_mm` slices whose world origin is shifted by `phase`
// slices, so the kept slices cut each ball at other heights.
MaskVolume ball(double radius, double slice_mm, std::int64_t slices, double phase) {
  MaskVolume v;
  v.dims = {40, 40, slices};
  v.voxel_to_world.topLeftCorner<3, 3>() = Eigen::Vector3d(1.0, 1.0, slice_mm).asDiagonal();
  v.voxel_to_world.block<3, 1>(0, 3) << -19.5, -19.5, -20.0 + phase * slice_mm;
  v.frame = WorldFrame::LPS;
  v.labels.assign(v.num_voxels(), 0);
  for (std::int64_t k = 0; k < slices; ++k)
    for (std::int64_t j = 0; j < 40; ++j)
      for (std::int64_t i = 0; i < 40; ++i) {
        const Eigen::Vector4d w = v.voxel_to_world * Eigen::Vector4d(double(i), double(j), double(k), 1);
        if (w.head<3>().norm() < radius) v.labels[v.index(i, j, k)] = 1;
      }
  return v;
}

// The ball of ball() at 1 mm slices and every k-th of its slices.
SlicePriorPair ball_pair(double radius, int k, double phase) {
  return {ball(radius, double(k), 44 / k, phase), ball(radius, 1.0, 44 / k * k, phase * k), k};
}

double mean_sphere_distance(const Mesh& m, double radius) {
  double sum = 0;
  for (Eigen::Index v = 0; v < m.vertices.rows(); ++v) sum += std::abs(m.vertices.row(v).norm() - radius);
  return sum / double(m.vertices.rows());
}

SlicePriorTrainingParams quick_params() {
  SlicePriorTrainingParams p;
  p.network.epochs = 30;
  return p;
}

TEST(SlicePrior, TrainedOnBallsBringsAnUnseenBallCloserToItsSphere) {
  std::vector<SlicePriorPair> pairs;
  for (const double radius : {9.0, 12.5, 16.0})
    for (const double phase : {0.0, 0.35, 0.7}) pairs.push_back(ball_pair(radius, 4, phase));
  regression::MlpTrainingReport report;
  const auto prior = std::make_shared<volume::SlicePrior>(train_slice_prior(pairs, quick_params(), &report));
  EXPECT_LT(report.validation_rmse, 0.8 * report.validation_rmse_zero);  // measured 0.254 vs 0.362 slices

  const MaskVolume unseen = ball(14.2, 4.0, 11, 0.55);
  volume::ShapeInterpolationParams params = reconstruction::SliceAwareParams{}.interpolation;
  const double without = mean_sphere_distance(volume::shape_interpolated_surface(unseen, params), 14.2);
  params.prior = prior;
  const double with = mean_sphere_distance(volume::shape_interpolated_surface(unseen, params), 14.2);
  // Measured: 0.260 mm without the prior, 0.184 with.
  EXPECT_LT(with, 0.85 * without) << "without the prior " << without << " mm, with " << with << " mm";
}

TEST(SlicePrior, LeavesTheKeptSlicesExactlyAsTheInterpolantHasThem) {
  const std::vector<SlicePriorPair> pairs{ball_pair(11.0, 4, 0.0), ball_pair(15.0, 4, 0.5)};
  const MaskVolume coarse = ball(13.0, 4.0, 11, 0.25);
  volume::ShapeInterpolationParams params = reconstruction::SliceAwareParams{}.interpolation;
  const volume::InterpolatedField plain = volume::interpolate_slices(coarse, params);
  params.prior = std::make_shared<volume::SlicePrior>(train_slice_prior(pairs, quick_params()));
  const volume::InterpolatedField corrected = volume::interpolate_slices(coarse, params);
  ASSERT_EQ(plain.geometry.dims, corrected.geometry.dims);
  const auto& g = plain.geometry;
  const std::int64_t plane = g.dims[0] * g.dims[1];
  std::int64_t kept_planes = 0;
  double moved_between = 0;
  for (std::int64_t f = 0; f < g.dims[2]; ++f) {
    const double z = (g.voxel_to_world * Eigen::Vector4d(0, 0, double(f), 1)).z();
    const double c = (coarse.voxel_to_world.inverse() * Eigen::Vector4d(0, 0, z, 1)).z();
    const bool kept = std::abs(c - std::round(c)) < 1e-6 && c > -0.5 && c < double(coarse.dims[2]) - 0.5;
    double moved = 0;
    for (std::int64_t i = f * plane; i < (f + 1) * plane; ++i)
      moved = std::max(moved, double(std::abs(plain.field[std::size_t(i)] - corrected.field[std::size_t(i)])));
    if (kept) {
      ++kept_planes;
      EXPECT_EQ(moved, 0.0) << "kept slice " << c;
    } else {
      moved_between = std::max(moved_between, moved);
    }
  }
  EXPECT_EQ(kept_planes, coarse.dims[2]);
  EXPECT_GT(moved_between, 0.01);  // mm: the prior does act between them
}

TEST(SlicePrior, RefusesPairsThatDoNotMatchTheirSliceFactor) {
  SlicePriorPair same_grid = ball_pair(10.0, 4, 0.0);
  same_grid.k = 1;
  EXPECT_EQ(test::thrown_kind([&] { slice_prior_samples(same_grid, {}, 1); }), ErrorKind::InvalidArgument);
  SlicePriorPair other_plane = ball_pair(10.0, 4, 0.0);
  other_plane.high_res = ball(10.0, 1.0, 44, 0.0);
  other_plane.high_res.dims[0] = 20;
  other_plane.high_res.labels.resize(other_plane.high_res.num_voxels());
  EXPECT_EQ(test::thrown_kind([&] { slice_prior_samples(other_plane, {}, 1); }), ErrorKind::InvalidArgument);
  EXPECT_EQ(test::thrown_kind([&] { train_slice_prior({}, {}); }), ErrorKind::InvalidArgument);
}

}  // namespace
}  // namespace medmesh::training
