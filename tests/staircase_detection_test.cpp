// Staircase detection on phantom pairs (issue 3): slice direction under random rotations, low
// confidence where there are no staircases, precision/recall against the phantom-defined truth
// (staircase_support.hpp), and real ridges kept as features.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "medmesh/staircase/detect_staircases.hpp"
#include "medmesh/synth/random.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "staircase_support.hpp"
#include "test_support.hpp"

namespace medmesh {
namespace {

using staircase::detect_staircases;
using staircase::StaircaseParams;

StaircaseParams estimating() {
  StaircaseParams params;
  params.force_estimate = true;
  return params;
}

TEST(StairsDetection, SliceDirectionUnderRandomRotations) {
  synth::Rng rng(2024);
  int cases = 0, within = 0;
  double worst = 0.0;
  for (auto kind : {synth::PhantomKind::Blob, synth::PhantomKind::Torus, synth::PhantomKind::Sphere,
                    synth::PhantomKind::Bone, synth::PhantomKind::Vessels, synth::PhantomKind::Sheet})
    for (int k : {3, 4, 5}) {
      auto phantom = synth::make_phantom(kind, 11 + static_cast<std::uint64_t>(k));
      const auto pair = test::small_pair(*phantom, k);
      for (int r = 0; r < 3; ++r) {
        const Mesh mesh = test::rotated(pair.coarse, rng.rotation());
        const auto det = detect_staircases(mesh, MeshTopology::build(mesh), estimating());
        const double error = test::axis_angle_deg(det.slice_direction, *mesh.slice_direction);
        ++cases;
        within += error <= 3.0;
        worst = std::max(worst, error);
        EXPECT_TRUE(det.estimated);
        if (error > 3.0)
          std::printf("  miss: %s k=%d rotation %d: %.2f deg, confidence %.2f\n", synth::to_string(kind), k, r, error,
                      det.confidence);
      }
    }
  std::printf("slice direction within 3 deg: %d / %d, worst %.2f deg\n", within, cases, worst);
  EXPECT_GE(within, 0.95 * cases);
}

TEST(StairsDetection, LowConfidenceWithoutStaircases) {
  // Isotropic MC (k = 1): every axis shows the same voxel steps, none is the slice axis.
  for (auto kind : {synth::PhantomKind::Blob, synth::PhantomKind::Bone, synth::PhantomKind::Vessels,
                    synth::PhantomKind::Sheet, synth::PhantomKind::Torus}) {
    auto phantom = synth::make_phantom(kind, 3);
    const auto pair = test::small_pair(*phantom, 1);
    const Mesh mesh = test::rotated(pair.coarse, synth::Rng(5).rotation());
    const auto det = detect_staircases(mesh, MeshTopology::build(mesh), estimating());
    std::printf("isotropic %-8s confidence %.3f\n", synth::to_string(kind), det.confidence);
    EXPECT_LT(det.confidence, 0.25) << synth::to_string(kind);
  }
  const Mesh sphere = test::icosphere(20.0, 5);
  const auto det = detect_staircases(sphere, MeshTopology::build(sphere), estimating());
  std::printf("smooth sphere confidence %.3f, %zu staircase vertices\n", det.confidence, det.staircase_count());
  EXPECT_LT(det.confidence, 0.25);
  // With staircases the same estimator is confident.
  auto blob = synth::make_phantom(synth::PhantomKind::Blob, 3);
  const auto pair = test::small_pair(*blob, 4);
  const auto stairs = detect_staircases(pair.coarse, MeshTopology::build(pair.coarse), estimating());
  std::printf("blob k=4 confidence %.3f\n", stairs.confidence);
  EXPECT_GT(stairs.confidence, 0.5);
}

TEST(StairsDetection, KnownAxisIsUsedUnlessEstimationIsForced) {
  auto phantom = synth::make_phantom(synth::PhantomKind::Blob, 4);
  const auto pair = test::small_pair(*phantom, 3);
  const MeshTopology topo = MeshTopology::build(pair.coarse);
  const auto known = detect_staircases(pair.coarse, topo);
  EXPECT_FALSE(known.estimated);
  EXPECT_DOUBLE_EQ(known.confidence, 1.0);
  EXPECT_LT(test::axis_angle_deg(known.slice_direction, Vec3::UnitZ()), 1e-9);
  StaircaseParams user;
  user.slice_direction = Vec3(0, 2, 0);
  const auto given = detect_staircases(pair.coarse, topo, user);
  EXPECT_LT(test::axis_angle_deg(given.slice_direction, Vec3::UnitY()), 1e-9);
  EXPECT_LT(given.staircase_count(), known.staircase_count() / 4);  // the wrong axis finds few steps
  const auto forced = detect_staircases(pair.coarse, topo, estimating());
  EXPECT_TRUE(forced.estimated);
  user.slice_direction = Vec3::Zero();
  EXPECT_THROW(detect_staircases(pair.coarse, topo, user), Error);
}

TEST(StairsDetection, PrecisionAndRecallOnFeaturelessPhantoms) {
  for (auto kind : {synth::PhantomKind::Blob, synth::PhantomKind::Torus, synth::PhantomKind::Sphere})
    for (int k : {3, 4, 5})
      for (std::uint64_t seed : {1u, 2u}) {
        auto phantom = synth::make_phantom(kind, seed);
        const auto pair = test::small_pair(*phantom, k);
        const auto det = detect_staircases(pair.coarse, MeshTopology::build(pair.coarse), estimating());
        const auto truth = test::staircase_truth(pair, *phantom);
        std::size_t tp = 0, fp = 0, fn = 0;
        for (std::size_t v = 0; v < truth.size(); ++v) {
          tp += truth[v] && det.staircase[v];
          fp += !truth[v] && det.staircase[v];
          fn += truth[v] && !det.staircase[v];
        }
        const double precision = double(tp) / double(std::max<std::size_t>(1, tp + fp));
        const double recall = double(tp) / double(std::max<std::size_t>(1, tp + fn));
        std::printf("%-7s k=%d seed %llu: %zu true staircase vertices, precision %.3f recall %.3f\n",
                    synth::to_string(kind), k, static_cast<unsigned long long>(seed), tp + fn, precision, recall);
        EXPECT_GT(tp + fn, 100u);
        EXPECT_GE(precision, 0.8);
        EXPECT_GE(recall, 0.8);
      }
}

// The bone's longitudinal creases (two cut planes meeting at 100-120 deg, plane/cylinder rims) run
// across the slices and must come out as real features, not stairs, as read and turned by a random
// rotation. The paper's 1-ring tensor finds few of them: at 1 mm the MC grid turns a 60-80 deg crease
// into 45 deg pixel steps that the unilateral filter (T = 0.6 < cos 45 deg) blends, so most crease
// vertices look like plain face vertices; the wider crease tensor (slice_crease_detection) finds them.
TEST(StairsDetection, RealRidgesStayFeatures) {
  std::size_t total = 0, features = 0, creases = 0, real = 0, stairs = 0;
  synth::Rng rng(31);
  for (std::uint64_t seed : {1u, 2u, 3u})
    for (int k : {3, 5}) {
      auto phantom = synth::make_phantom(synth::PhantomKind::Bone, seed);
      const auto pair = test::small_pair(*phantom, k);
      const auto ridge = test::ridge_truth(pair.coarse, *phantom, *pair.coarse.slice_direction);
      for (int turned = 0; turned < 2; ++turned) {
        const Mesh mesh = turned ? test::rotated(pair.coarse, rng.rotation()) : pair.coarse;
        const auto det = detect_staircases(mesh, MeshTopology::build(mesh), estimating());
        std::size_t n = 0, f = 0, c = 0, r = 0, s = 0;
        for (std::size_t v = 0; v < ridge.size(); ++v) {
          if (!ridge[v]) continue;
          ++n;
          f += staircase::is_feature(det.voting.classes[v]);
          c += det.crease[v];
          r += det.label(v) == staircase::VertexLabel::RealFeature;
          s += det.staircase[v];
        }
        std::printf(
            "bone seed %llu k=%d%s: %zu ridge vertices: %zu voted features, %zu creases; %zu real, %zu staircase\n",
            static_cast<unsigned long long>(seed), k, turned ? " turned" : "", n, f, c, r, s);
        EXPECT_GT(n, 20u);
        total += n, features += f, creases += c, real += r, stairs += s;
      }
    }
  std::printf(
      "ridge vertices: %zu, voted features %.1f %%, creases %.1f %%, real features %.1f %%, staircase %.1f %%\n", total,
      100.0 * double(features) / double(total), 100.0 * double(creases) / double(total),
      100.0 * double(real) / double(total), 100.0 * double(stairs) / double(total));
  EXPECT_GE(double(real), 0.9 * double(total));
  EXPECT_LE(double(stairs), 0.1 * double(total));
}

// Where only the staircase flags are used (the cascade, the staircase filter, training), the crease
// pass is skipped: on the bone, whose ridges are creases, the flags, classes and direction stay
// exactly those of full detection and no vertex is a crease.
TEST(StairsDetection, FlagsOnlyDetectionKeepsEveryStaircaseFlag) {
  auto phantom = synth::make_phantom(synth::PhantomKind::Bone, 2);
  const auto pair = test::small_pair(*phantom, 4);
  const MeshTopology topo = MeshTopology::build(pair.coarse);
  const auto full = detect_staircases(pair.coarse, topo, estimating());
  const auto flags = detect_staircases(pair.coarse, topo, staircase::staircase_flags_only(estimating()));
  ASSERT_GT(full.crease_count(), 0u) << "the bone's ridges are creases";
  EXPECT_EQ(flags.crease_count(), 0u);
  EXPECT_GT(full.staircase_count(), 0u);
  EXPECT_EQ(flags.staircase, full.staircase);
  EXPECT_EQ(flags.voting.classes, full.voting.classes);
  EXPECT_EQ(flags.slice_direction, full.slice_direction);
}

// The crease test must not invent features on smooth stair-stepped shapes: an edge along the slice
// axis is rare there, and the stairs' own edges lie in the slice planes.
TEST(StairsDetection, NoCreasesOnFeaturelessPhantoms) {
  synth::Rng rng(17);
  for (auto kind : {synth::PhantomKind::Blob, synth::PhantomKind::Torus, synth::PhantomKind::Sphere})
    for (int k : {3, 5}) {
      auto phantom = synth::make_phantom(kind, 4);
      const auto pair = test::small_pair(*phantom, k);
      const Mesh mesh = test::rotated(pair.coarse, rng.rotation());
      const auto det = detect_staircases(mesh, MeshTopology::build(mesh), estimating());
      const double share = double(det.crease_count()) / double(mesh.num_vertices());
      std::printf("%-7s k=%d turned: %zu of %zu vertices on creases (%.2f %%)\n", synth::to_string(kind), k,
                  det.crease_count(), mesh.num_vertices(), 100.0 * share);
      EXPECT_LE(share, 0.01) << synth::to_string(kind) << " k=" << k;
    }
}

// Real HR masks: the coarse mesh of every 4th slice, direction estimated and compared with the
// mask's slice axis, once as read and once turned by a random rotation (oblique axis). Meshes above
// 30k faces are left out to keep the test short.
TEST(StairsDetection, RealMasks) {
  const auto data = test::shared_data_dir();
  if (!data || !std::filesystem::exists(*data / "real")) GTEST_SKIP() << "no ../shared/data/real";
  int cases = 0, within = 0;
  synth::Rng rng(99);
  for (const auto& entry : std::filesystem::directory_iterator(*data / "real")) {
    const auto path = entry.path() / "hr_mask.nii.gz";
    if (!std::filesystem::exists(path)) continue;
    const MaskVolume hr = volume::read_volume_file(path);
    synth::PairParams p;
    p.k = 4;
    const MaskVolume coarse = synth::keep_every_kth_slice(hr, hr.slice_axis(), p.k);
    const Mesh mesh = volume::marching_cubes(coarse);
    if (mesh.num_faces() > 30000) continue;
    const auto det = detect_staircases(mesh, MeshTopology::build(mesh), estimating());
    const double error = test::axis_angle_deg(det.slice_direction, coarse.slice_direction());
    const Mesh turned = test::rotated(mesh, rng.rotation());
    const auto det_turned = detect_staircases(turned, MeshTopology::build(turned), estimating());
    const double error_turned = test::axis_angle_deg(det_turned.slice_direction, *turned.slice_direction);
    cases += 2;
    within += (error <= 3.0) + (error_turned <= 3.0);
    std::printf("%-34s %7zu faces: %5.2f deg off (rotated %5.2f), confidence %.2f, %zu staircase vertices\n",
                entry.path().filename().c_str(), mesh.num_faces(), error, error_turned, det.confidence,
                det.staircase_count());
  }
  std::printf("real masks within 3 deg: %d / %d\n", within, cases);
  EXPECT_GE(within, 0.95 * cases);
}

// The HR masks themselves: the 0.5 and 1 mm isotropic ones have no slice axis to find and must
// report low confidence. The frog masks (1.5 mm slices, 1 mm in-plane, far below k = 3) have one;
// there the estimate may fail, but never confidently: confidence >= 0.25 only within 5 deg. (The
// confidence ramp of SliceDirectionParams was set from these masks.) Meshes above 50k faces are
// left out to keep the test short.
TEST(StairsDetection, RealHighResolutionMasks) {
  const auto data = test::shared_data_dir();
  if (!data || !std::filesystem::exists(*data / "real")) GTEST_SKIP() << "no ../shared/data/real";
  for (const auto& entry : std::filesystem::directory_iterator(*data / "real")) {
    const auto path = entry.path() / "hr_mask.nii.gz";
    if (!std::filesystem::exists(path)) continue;
    const MaskVolume hr = volume::read_volume_file(path);
    const Mesh mesh = volume::marching_cubes(hr);
    if (mesh.num_faces() > 50000) continue;
    const auto det = detect_staircases(mesh, MeshTopology::build(mesh), estimating());
    const Vec3 spacing = hr.spacing();
    const bool isotropic = spacing.maxCoeff() < 1.1 * spacing.minCoeff();
    const double error = test::axis_angle_deg(det.slice_direction, hr.slice_direction());
    std::printf("%-34s %s %6zu faces: confidence %.2f, %5.1f deg from the mask's third/slice axis\n",
                entry.path().filename().c_str(), isotropic ? "isotropic  " : "anisotropic", mesh.num_faces(),
                det.confidence, error);
    if (isotropic) {
      EXPECT_LT(det.confidence, 0.25) << entry.path().filename();
    } else if (det.confidence >= 0.25) {
      EXPECT_LE(error, 5.0) << entry.path().filename();
    }
  }
}

}  // namespace
}  // namespace medmesh
