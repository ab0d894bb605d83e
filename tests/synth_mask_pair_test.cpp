#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "medmesh/error.hpp"
#include "medmesh/synth/gaussian_blur.hpp"
#include "medmesh/synth/phantom_sampling.hpp"
#include "medmesh/synth/slice_subsample.hpp"
#include "medmesh/synth/synth_pair.hpp"
#include "medmesh/topology/mesh_cleaning.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "test_support.hpp"

using namespace medmesh;
using namespace medmesh::synth;

namespace {

// Ball of radius r voxelised on a grid of the given spacing (optionally anisotropic along z).
MaskVolume voxelised_sphere(double radius, double spacing, double z_spacing, Vec3* centre = nullptr) {
  const Vec3 c(0.13, -0.21, 0.07);
  MaskVolume mask = grid_around({c - Vec3::Constant(radius), c + Vec3::Constant(radius)}, spacing, 2.0);
  mask.dims[2] = static_cast<std::int64_t>(std::ceil(mask.dims[2] * spacing / z_spacing));
  mask.voxel_to_world(2, 2) = z_spacing;
  mask.voxel_to_world(2, 3) = c.z() - 0.5 * z_spacing * double(mask.dims[2] - 1);
  mask.labels.assign(mask.num_voxels(), 0);
  for (std::int64_t k = 0; k < mask.dims[2]; ++k)
    for (std::int64_t j = 0; j < mask.dims[1]; ++j)
      for (std::int64_t i = 0; i < mask.dims[0]; ++i) {
        const Vec3 p = (mask.voxel_to_world * Eigen::Vector4d(double(i), double(j), double(k), 1.0)).head<3>();
        mask.labels[mask.index(i, j, k)] = (p - c).norm() < radius ? 1 : 0;
      }
  if (centre) *centre = c;
  return mask;
}

}  // namespace

// The documented error floor of "MC of the lightly blurred HR mask" references (synth_pair.hpp).
TEST(SynthMaskPair, BlurredMaskReferenceErrorFloorOnSphere) {
  const double radius = 12.0;
  Vec3 c;
  const MaskVolume hr = voxelised_sphere(radius, 0.5, 0.5, &c);
  const SynthPair pair = make_mask_pair(hr, PairParams{});
  double sum = 0.0, largest = 0.0;
  for (Eigen::Index v = 0; v < pair.reference.vertices.rows(); ++v) {
    const double d = std::abs((pair.reference.vertices.row(v).transpose() - c).norm() - radius);
    sum += d;
    largest = std::max(largest, d);
  }
  const double mean = sum / double(pair.reference.num_vertices());
  EXPECT_LT(mean, 0.06);    // measured 0.039 mm at sigma 0.75 voxel
  EXPECT_LT(largest, 0.3);  // measured 0.21 mm
  EXPECT_TRUE(topology::inspect_mesh(pair.reference).closed);
  EXPECT_TRUE(topology::inspect_mesh(pair.coarse).closed);
  EXPECT_EQ(pair.meta["source"], "mask");
  EXPECT_EQ(pair.meta["reference"]["blur_sigma_voxels"], 0.75);
}

TEST(SynthMaskPair, DefaultAxisIsTheThickestAndCoarseSpacingIsKTimes) {
  const MaskVolume hr = voxelised_sphere(8.0, 1.0, 1.5);
  PairParams p;
  p.k = 3;
  const SynthPair pair = make_mask_pair(hr, p);
  EXPECT_EQ(pair.meta["axis"], "z");
  EXPECT_NEAR(pair.coarse_mask.spacing()[2], 4.5, 1e-12);
  EXPECT_NEAR(pair.coarse_mask.spacing()[0], 1.0, 1e-12);
  EXPECT_EQ(pair.coarse_mask.dims[2], (hr.dims[2] - 1 + 2) / 3 + 1);
  EXPECT_NEAR(signed_volume(pair.coarse) / signed_volume(pair.reference), 1.0, 0.08);
  p.axis = 0;
  EXPECT_NEAR(make_mask_pair(hr, p).coarse_mask.spacing()[0], 3.0, 1e-12);
}

TEST(SynthMaskPair, SubsamplingPastTheGridEndIsEmpty) {
  MaskVolume hr;
  hr.dims = {3, 3, 8};
  hr.labels.assign(hr.num_voxels(), 0);
  for (std::int64_t k = 0; k < 8; ++k) hr.labels[hr.index(1, 1, k)] = 7;
  const MaskVolume coarse = keep_every_kth_slice(hr, 2, 5);
  ASSERT_EQ(coarse.dims[2], 3);  // HR slices 0, 5 and (past the end) 10
  EXPECT_EQ(coarse.at(1, 1, 0), 1);
  EXPECT_EQ(coarse.at(1, 1, 1), 1);
  EXPECT_EQ(coarse.at(1, 1, 2), 0);
  EXPECT_THROW(keep_every_kth_slice(hr, 3, 2), Error);
  EXPECT_THROW(keep_every_kth_slice(hr, 2, 0), Error);
}

TEST(SynthMaskPair, BlurKeepsMassAndHalfLevelAtFlatBoundary) {
  MaskVolume slab;
  slab.dims = {20, 6, 6};
  slab.labels.assign(slab.num_voxels(), 0);
  for (std::int64_t k = 0; k < 6; ++k)
    for (std::int64_t j = 0; j < 6; ++j)
      for (std::int64_t i = 5; i < 15; ++i) slab.labels[slab.index(i, j, k)] = 1;
  const std::vector<float> b = gaussian_blur_indicator(slab, 0.75);
  // Along x the profile is symmetric about the boundary between voxels 4 and 5.
  const std::int64_t j = 3, k = 3;
  EXPECT_NEAR(b[slab.index(4, j, k)] + b[slab.index(5, j, k)], b[slab.index(10, j, k)], 1e-4);
  EXPECT_LT(b[slab.index(4, j, k)], 0.5f);
  EXPECT_GT(b[slab.index(5, j, k)], 0.5f);
  double line = 0.0;
  for (std::int64_t i = 0; i < 20; ++i) line += b[slab.index(i, j, k)];
  EXPECT_NEAR(line, 10.0 * b[slab.index(10, j, k)], 1e-3);
  EXPECT_THROW(gaussian_blur_indicator(slab, 0.0), Error);
}

TEST(SynthMaskPair, RealMasksGiveClosedPairs) {
  const auto data = test::shared_data_dir();
  if (!data) GTEST_SKIP() << "shared data not present";
  for (const char* name : {"substantia_nigra_left_bigbrain", "frog_heart"}) {
    const auto path = *data / "real" / name / "hr_mask.nii.gz";
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " missing";
    const MaskVolume hr = volume::read_volume_file(path);
    PairParams p;
    p.k = 3;
    const SynthPair pair = make_mask_pair(hr, p);
    EXPECT_EQ(pair.meta["axis"], "z") << name;
    EXPECT_NEAR(pair.coarse_mask.spacing()[2], 3.0 * hr.spacing()[2], 1e-9);
    EXPECT_TRUE(topology::inspect_mesh(pair.reference).closed) << name;
    const double voxels = pair.meta["volumes_mm3"]["hr_mask"];
    EXPECT_NEAR(signed_volume(pair.reference) / voxels, 1.0, 0.05) << name;
    EXPECT_NEAR(signed_volume(pair.coarse) / voxels, 1.0, 0.15) << name;
  }
}
