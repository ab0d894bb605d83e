// The constrained higher-order implicit on masks with a known answer: a sphere and an ellipsoid
// sliced 6x coarser than their pixels. Alone it must be closer to the true surface than the cubic
// interpolant it starts from, keep every kept-slice pixel centre on its own side, lower the
// smoothness energy, honour its bounds and data term, and give the same bits on any thread count
// and with or without AVX2.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include <tbb/task_arena.h>

#include "medmesh/metrics/slice_consistency.hpp"
#include "medmesh/metrics/triangle_index.hpp"
#include "medmesh/volume/constrained_implicit.hpp"
#include "medmesh/volume/slice_stack.hpp"
#include "test_support.hpp"

namespace medmesh {
namespace {

// The slice-aware interpolant (Catmull-Rom, domed caps) on an isotropic grid.
volume::ShapeInterpolationParams cubic() {
  volume::ShapeInterpolationParams p;
  p.interpolation = volume::SliceInterpolation::CatmullRom;
  p.dome_caps = true;
  p.clamp_slices = 2.0;
  p.target_spacing_mm = 0.5;
  return p;
}

struct Solved {
  volume::SampleField start, field;
  volume::ConstrainedImplicitReport report;
  volume::KeptPlanes kept;
  MaskVolume grid;
};

Solved solve(const MaskVolume& mask, const volume::ConstrainedImplicitParams& params) {
  const volume::SliceStack stack(mask, cubic());
  Solved s;
  s.start = stack.field();
  s.field = s.start;
  s.kept = {stack.slice_axis(), stack.steps_per_slice(), stack.steps_per_slice(), stack.kept_slices()};
  s.grid = stack.geometry();
  s.report = volume::solve_constrained_implicit(s.field, s.grid, s.kept, 0.5, params);
  return s;
}

TEST(ConstrainedImplicit, AloneCloserToTheTrueSurfaceThanTheCubicItStartsFrom) {
  for (const Vec3& semi : {Vec3(9, 9, 9), Vec3(11, 8, 7)}) {
    SCOPED_TRACE(semi.transpose());
    const Vec3 centre(13, 13, 13);
    const MaskVolume mask = test::ellipsoid_mask(semi, 3.0, centre);
    const double e_cubic = test::mean_ellipsoid_error(volume::shape_interpolated_surface(mask, cubic()), semi, centre);
    const Mesh implicit = volume::constrained_implicit_surface(mask, cubic());
    const double e_implicit = test::mean_ellipsoid_error(implicit, semi, centre);
    EXPECT_LT(e_implicit, 0.9 * e_cubic) << "implicit " << e_implicit << " mm, cubic " << e_cubic << " mm";
    // Pure smoothness shrinks convex shapes a little between the slices (0.974 on the ellipsoid):
    // why the slice-aware pipeline adds a data term.
    EXPECT_NEAR(signed_volume(implicit) / (4.0 / 3.0 * std::numbers::pi * semi.prod()), 1.0, 0.035);
  }
}

TEST(ConstrainedImplicit, EveryKeptPixelCentreStaysOnItsSide) {
  const Vec3 semi(10, 7, 8), centre(12, 12, 12);
  const MaskVolume mask = test::ellipsoid_mask(semi, 3.0, centre);
  const Mesh m = volume::constrained_implicit_surface(mask, cubic());
  const metrics::SliceConsistency c = metrics::slice_consistency(metrics::TriangleIndex(m), m, mask);
  EXPECT_GT(c.interior_pixels, 1000u);
  EXPECT_EQ(c.interior_wrong, 0u);
  // The sign constraints hold at every kept pixel centre, the label boundary's included.
  EXPECT_EQ(c.boundary_agree, c.boundary_pixels);
}

TEST(ConstrainedImplicit, LowersTheEnergyWithinItsBoundsAndLeavesTheRestAlone) {
  const MaskVolume mask = test::ellipsoid_mask(Vec3(9, 9, 9), 3.0, Vec3(13, 13, 13));
  const volume::ConstrainedImplicitParams params;
  const Solved s = solve(mask, params);
  EXPECT_GT(s.report.free_samples, 10'000u);
  // Only the kept planes are constrained: their band samples, counted here, and no other.
  std::size_t on_kept_planes = 0;
  for (std::int64_t k = s.kept.first; k < s.grid.dims[2] - 2; k += s.kept.stride)
    for (std::int64_t j = 2; j + 2 < s.grid.dims[1]; ++j)
      for (std::int64_t i = 2; i + 2 < s.grid.dims[0]; ++i)
        on_kept_planes += std::abs(s.start[s.grid.index(i, j, k)]) < static_cast<float>(params.band_pixels * 0.5);
  EXPECT_GT(s.report.constrained_samples, 1'000u);
  EXPECT_EQ(s.report.constrained_samples, on_kept_planes);
  EXPECT_LT(4 * s.report.constrained_samples, s.report.free_samples);
  EXPECT_LT(s.report.energy_after, 0.5 * s.report.energy_before);
  const float band = static_cast<float>(params.band_pixels * 0.5);
  const float margin = static_cast<float>(params.margin_pixels * 0.5);
  std::size_t moved = 0;
  for (std::int64_t k = 0; k < s.grid.dims[2]; ++k)
    for (std::int64_t j = 0; j < s.grid.dims[1]; ++j)
      for (std::int64_t i = 0; i < s.grid.dims[0]; ++i) {
        const std::size_t p = s.grid.index(i, j, k);
        if (!(std::abs(s.start[p]) < band)) {
          ASSERT_EQ(s.field[p], s.start[p]) << "outside the band at " << i << "," << j << "," << k;
          continue;
        }
        moved += s.field[p] != s.start[p];
        const std::int64_t along = k - s.kept.first;
        if (along < 0 || along % s.kept.stride != 0) continue;
        if (s.start[p] > 0)
          ASSERT_GE(s.field[p], margin);
        else
          ASSERT_LE(s.field[p], -margin);
      }
  EXPECT_GT(moved, s.report.free_samples / 2);
}

// A fixed number of steps (no early stop), so that each weight is compared at the same effort: the
// heavier the data term, the closer the field stays to where it started.
TEST(ConstrainedImplicit, TheDataTermHoldsTheFieldNearItsStart) {
  const MaskVolume mask = test::ellipsoid_mask(Vec3(9, 9, 9), 3.0, Vec3(13, 13, 13));
  const auto mean_change = [&](double weight) {
    volume::ConstrainedImplicitParams params;
    params.data_weight = weight;
    params.tolerance_mm = 0;
    params.max_iterations = 150;
    const Solved s = solve(mask, params);
    double change = 0;
    for (std::size_t p = 0; p < s.field.size(); ++p) change += std::abs(s.field[p] - s.start[p]);
    return change / double(s.report.free_samples);
  };
  // Measured 0.103, 0.064 and 0.0009 mm. Weight 2 (the pipeline's) still lets the pixel ripple go;
  // 2000 holds even one-pixel wavelengths.
  const double free = mean_change(0.0), light = mean_change(2.0), heavy = mean_change(2000.0);
  EXPECT_GT(free, 0.05);  // mm
  EXPECT_LT(light, 0.8 * free) << free << " " << light;
  EXPECT_LT(heavy, 0.05 * light) << light << " " << heavy;
}

// Every exit path leaves the iterate, not the extrapolated point, in the field: after three steps
// (momentum already on) the bounds still hold.
TEST(ConstrainedImplicit, StoppedEarlyTheBoundsStillHold) {
  const MaskVolume mask = test::ellipsoid_mask(Vec3(9, 9, 9), 3.0, Vec3(13, 13, 13));
  volume::ConstrainedImplicitParams params;
  params.max_iterations = 3;
  const Solved s = solve(mask, params);
  EXPECT_EQ(s.report.iterations, 3);
  const float margin = static_cast<float>(params.margin_pixels * 0.5);
  std::size_t checked = 0;
  for (std::int64_t k = s.kept.first; k < s.grid.dims[2]; k += s.kept.stride)
    for (std::int64_t j = 0; j < s.grid.dims[1]; ++j)
      for (std::int64_t i = 0; i < s.grid.dims[0]; ++i) {
        const std::size_t p = s.grid.index(i, j, k);
        if (s.field[p] == s.start[p]) continue;
        ++checked;
        if (s.start[p] > 0)
          ASSERT_GE(s.field[p], margin);
        else
          ASSERT_LE(s.field[p], -margin);
      }
  EXPECT_GT(checked, 1000u);
}

// Slices along the first voxel axis: the same world-space mask with its voxel axes permuted gives
// the same surface (up to the order of floating-point sums).
TEST(ConstrainedImplicit, AnySliceAxisGivesTheSameSurface) {
  const Vec3 semi(11, 8, 7), centre(13, 13, 13);
  const MaskVolume mask = test::ellipsoid_mask(semi, 3.0, centre);
  MaskVolume permuted = mask;  // voxel (i, j, k) of `mask` is voxel (k, i, j) here
  permuted.dims = {mask.dims[2], mask.dims[0], mask.dims[1]};
  permuted.voxel_to_world.col(0) = mask.voxel_to_world.col(2);
  permuted.voxel_to_world.col(1) = mask.voxel_to_world.col(0);
  permuted.voxel_to_world.col(2) = mask.voxel_to_world.col(1);
  for (std::int64_t k = 0; k < mask.dims[2]; ++k)
    for (std::int64_t j = 0; j < mask.dims[1]; ++j)
      for (std::int64_t i = 0; i < mask.dims[0]; ++i) permuted.labels[permuted.index(k, i, j)] = mask.at(i, j, k);
  ASSERT_EQ(permuted.slice_axis(), 0);
  const Mesh along_z = volume::constrained_implicit_surface(mask, cubic());
  const Mesh along_x = volume::constrained_implicit_surface(permuted, cubic());
  EXPECT_EQ(along_x.num_faces(), along_z.num_faces());
  EXPECT_NEAR(signed_volume(along_x), signed_volume(along_z), 1e-4 * signed_volume(along_z));
  EXPECT_NEAR(test::mean_ellipsoid_error(along_x, semi, centre), test::mean_ellipsoid_error(along_z, semi, centre),
              1e-4);
}

TEST(ConstrainedImplicit, SameBitsOnOneThreadAndOnAll) {
  const MaskVolume mask = test::ellipsoid_mask(Vec3(11, 8, 7), 3.0, Vec3(13, 13, 13));
  const Solved all = solve(mask, {});
  Solved one;
  tbb::task_arena(1).execute([&] { one = solve(mask, {}); });
  EXPECT_EQ(one.report.iterations, all.report.iterations);
  EXPECT_TRUE(one.field == all.field);
}

// The AVX2 steps (where this CPU has AVX2) against the baseline SSE2 steps: no FMA and no
// reassociation, so the same bits; with the data term, so that every term of the step is used.
TEST(ConstrainedImplicit, VectorUnitsGiveTheBaselineBits) {
  const MaskVolume mask = test::ellipsoid_mask(Vec3(11, 8, 7), 3.0, Vec3(13, 13, 13));
  volume::ConstrainedImplicitParams params;
  params.data_weight = 2.0;
  const Solved vector = solve(mask, params);
  params.vector_units = false;
  const Solved baseline = solve(mask, params);
  if (!__builtin_cpu_supports("avx2")) GTEST_SKIP() << "this CPU has no AVX2: both runs took the baseline code";
  EXPECT_GT(vector.report.iterations, 5);
  EXPECT_EQ(vector.report.iterations, baseline.report.iterations);
  EXPECT_TRUE(vector.field == baseline.field);
  EXPECT_NE(vector.field, vector.start);  // the solve moved the field
}

TEST(ConstrainedImplicit, RefusesAbsurdParameters) {
  const MaskVolume mask = test::ellipsoid_mask(Vec3(5, 5, 5), 3.0, Vec3(7, 7, 7));
  for (const auto& change : std::initializer_list<void (*)(volume::ConstrainedImplicitParams&)>{
           [](volume::ConstrainedImplicitParams& p) { p.band_pixels = 0; },
           [](volume::ConstrainedImplicitParams& p) { p.band_pixels = std::nan(""); },
           [](volume::ConstrainedImplicitParams& p) { p.max_iterations = -1; },
           [](volume::ConstrainedImplicitParams& p) { p.data_weight = -1; },
           [](volume::ConstrainedImplicitParams& p) { p.margin_pixels = -0.1; }}) {
    volume::ConstrainedImplicitParams params;
    change(params);
    std::string message;
    EXPECT_EQ(test::thrown_kind([&] { volume::constrained_implicit_surface(mask, cubic(), params); }, &message),
              ErrorKind::InvalidArgument);
    EXPECT_NE(message.find("constrained implicit"), std::string::npos) << message;
  }
}

}  // namespace
}  // namespace medmesh
