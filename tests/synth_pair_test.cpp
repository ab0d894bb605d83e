#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <map>

#include "medmesh/error.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/synth/random.hpp"
#include "medmesh/synth/synth_pair.hpp"
#include "medmesh/topology/mesh_cleaning.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "test_support.hpp"

using namespace medmesh;
using namespace medmesh::synth;

namespace {

// Small grids keep each pair well under a second.
PairParams test_params(int k = 4, double ref_spacing = 0.5) {
  PairParams p;
  p.k = k;
  p.hr_spacing = 1.0;
  p.ref_spacing = ref_spacing;
  return p;
}

// Area share of faces whose normal is within 5 degrees of a coordinate axis: large on MC
// staircases, small on a smooth surface.
double axis_aligned_share(const Mesh& mesh) {
  const Positions n = face_normals(mesh);
  const Eigen::VectorXd a = face_areas(mesh);
  const double c = std::cos(5.0 * 3.14159265358979323846 / 180.0);
  double aligned = 0.0;
  for (Eigen::Index f = 0; f < n.rows(); ++f)
    if (n.row(f).cwiseAbs().maxCoeff() > c) aligned += a[f];
  return aligned / a.sum();
}

// Largest angle (degrees) between the normals of two edge-adjacent faces, ignoring MC slivers
// (under a tenth of the mean face area), whose normals are noise.
double max_normal_turn(const Mesh& mesh) {
  const Positions n = face_normals(mesh);
  const Eigen::VectorXd area = face_areas(mesh);
  const double sliver = 0.1 * area.mean();
  std::map<std::pair<int, int>, Eigen::Index> first;
  double largest = 0.0;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    for (int i = 0; i < 3; ++i) {
      const auto key = std::minmax(mesh.faces(f, i), mesh.faces(f, (i + 1) % 3));
      const auto [it, fresh] = first.emplace(key, f);
      if (fresh || area[f] < sliver || area[it->second] < sliver) continue;
      const double cosine = std::clamp(n.row(f).dot(n.row(it->second)), -1.0, 1.0);
      largest = std::max(largest, std::acos(cosine) * 180.0 / 3.14159265358979323846);
    }
  return largest;
}

std::string file_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST(SynthPair, CoarseMaskKeepsEveryKthSlice) {
  const auto phantom = make_phantom(PhantomKind::Blob, 1);
  for (int axis : {0, 2}) {
    PairParams p = test_params(3, 1.0);
    p.axis = axis;
    const SynthPair pair = make_phantom_pair(*phantom, p);
    const Vec3 hr = pair.hr_mask.spacing(), coarse = pair.coarse_mask.spacing();
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(coarse[i], i == axis ? 3.0 * hr[i] : hr[i], 1e-12);
    EXPECT_EQ((pair.hr_mask.dims[axis] - 1) % 3, 0);
    EXPECT_EQ(pair.coarse_mask.dims[axis], (pair.hr_mask.dims[axis] - 1) / 3 + 1);
    // The coarse voxels are the HR voxels of the kept slices (nearest subsampling).
    for (std::int64_t k = 0; k < pair.coarse_mask.dims[2]; ++k)
      for (std::int64_t j = 0; j < pair.coarse_mask.dims[1]; ++j)
        for (std::int64_t i = 0; i < pair.coarse_mask.dims[0]; ++i) {
          std::int64_t h[3] = {i, j, k};
          h[axis] *= 3;
          ASSERT_EQ(pair.coarse_mask.at(i, j, k), pair.hr_mask.at(h[0], h[1], h[2]));
        }
    Vec3 expected = Vec3::Zero();
    expected[axis] = 1.0;
    ASSERT_TRUE(pair.coarse.slice_direction.has_value());
    EXPECT_NEAR((*pair.coarse.slice_direction - expected).norm(), 0.0, 1e-12);
    EXPECT_EQ(pair.meta["axis"], std::string(1, axis_name(axis)));
  }
}

TEST(SynthPair, ReferenceOnZeroSetAndFreeOfStaircases) {
  for (PhantomKind kind : {PhantomKind::Blob, PhantomKind::Bone, PhantomKind::Torus}) {
    // Rotated, so that flat faces and circular bands of the shape itself are not axis-aligned.
    const auto phantom = rotate_phantom(make_phantom(kind, 2), Rng(2).rotation());
    const SynthPair pair = make_phantom_pair(*phantom, test_params());
    double largest = 0.0;
    for (Eigen::Index v = 0; v < pair.reference.vertices.rows(); ++v)
      largest = std::max(largest, std::abs(phantom->eval(pair.reference.vertices.row(v).transpose())));
    EXPECT_LT(largest, 1e-3 * 0.5) << to_string(kind);
    const double ref_share = axis_aligned_share(pair.reference);
    const double coarse_share = axis_aligned_share(pair.coarse);
    EXPECT_LT(ref_share, 0.1) << to_string(kind);
    EXPECT_GT(coarse_share, 0.2) << to_string(kind);
  }
}

TEST(SynthPair, UnprojectedReferenceStillCloseToZeroSet) {
  const auto phantom = make_phantom(PhantomKind::Blob, 4);
  PairParams p = test_params();
  p.project_reference = false;
  const SynthPair pair = make_phantom_pair(*phantom, p);
  double sum = 0.0, largest = 0.0;
  for (Eigen::Index v = 0; v < pair.reference.vertices.rows(); ++v) {
    const double f = std::abs(phantom->eval(pair.reference.vertices.row(v).transpose()));
    sum += f;
    largest = std::max(largest, f);
  }
  EXPECT_LT(sum / double(pair.reference.num_vertices()), 0.02 * p.ref_spacing);
  EXPECT_LT(largest, 0.2 * p.ref_spacing);
}

TEST(SynthPair, CoarseMeshClosedWithReferenceVolume) {
  for (PhantomKind kind : {PhantomKind::Blob, PhantomKind::Bone, PhantomKind::Torus, PhantomKind::Sphere}) {
    const auto phantom = rotate_phantom(make_phantom(kind, 5), Rng(5).rotation());
    // k = 3 at 1 mm: 3 mm slices, several per structure (the torus tube is 8-16 mm thick).
    const SynthPair pair = make_phantom_pair(*phantom, test_params(3));
    const topology::CleaningReport coarse = topology::inspect_mesh(pair.coarse),
                                   reference = topology::inspect_mesh(pair.reference);
    EXPECT_TRUE(coarse.closed) << to_string(kind);
    EXPECT_TRUE(reference.closed) << to_string(kind);
    const double v_ref = signed_volume(pair.reference), v_coarse = signed_volume(pair.coarse);
    EXPECT_GT(v_ref, 0.0);
    EXPECT_NEAR(v_coarse / v_ref, 1.0, 0.05) << to_string(kind);
    if (const auto analytic = phantom->analytic_volume()) {
      EXPECT_NEAR(v_ref / *analytic, 1.0, 0.005);
    }
    EXPECT_EQ(pair.meta["closed"]["coarse"], true);
  }
}

TEST(SynthPair, BoneReferenceHasRealRidgeBlobDoesNot) {
  const auto bone = make_phantom(PhantomKind::Bone, 3);
  const auto blob = make_phantom(PhantomKind::Blob, 3);
  const double bone_turn = max_normal_turn(make_phantom_pair(*bone, test_params()).reference);
  const double blob_turn = max_normal_turn(make_phantom_pair(*blob, test_params()).reference);
  // The bone's ridge and rim (interior angles 100-120 and ~90 deg) survive in the reference:
  // dihedral angles well below 180 deg; the smooth organ stays far from that.
  EXPECT_GT(bone_turn, 60.0);
  EXPECT_LT(blob_turn, 40.0);
  const double interior = bone->parameters()["ridge_interior_angle_deg"];
  EXPECT_GE(interior, 100.0 - 1e-9);
  EXPECT_LE(interior, 120.0 + 1e-9);
}

TEST(SynthPair, SameSeedIdenticalFilesDifferentSeedDifferent) {
  const auto dir = test::temp_dir();
  PairParams p = test_params(3, 1.0);
  p.noise.amplitude_voxels = 1.0;
  p.noise.seed = 77;
  for (const char* name : {"a", "b"}) {
    auto phantom = rotate_phantom(make_phantom(PhantomKind::Vessels, 9), Rng(9).rotation());
    write_pair(make_phantom_pair(*phantom, p), dir / name);
  }
  auto other = rotate_phantom(make_phantom(PhantomKind::Vessels, 10), Rng(10).rotation());
  write_pair(make_phantom_pair(*other, p), dir / "c");
  for (const char* file : {"hr_mask.nii.gz", "coarse_mask.nii.gz", "coarse.ply", "reference.ply", "meta.json"}) {
    const std::string a = file_bytes(dir / "a" / file);
    ASSERT_FALSE(a.empty()) << file;
    EXPECT_EQ(a, file_bytes(dir / "b" / file)) << file;
    EXPECT_NE(a, file_bytes(dir / "c" / file)) << file;
  }
  const Mesh coarse = io::read_mesh_file(dir / "a" / "coarse.ply");
  EXPECT_GT(coarse.num_faces(), 100u);
  const MaskVolume mask = volume::read_volume_file(dir / "a" / "coarse_mask.nii.gz");
  EXPECT_NEAR(mask.spacing()[2], 3.0, 1e-6);
  EXPECT_EQ(mask.frame, WorldFrame::RAS);
  std::ifstream meta_file(dir / "a" / "meta.json");
  const auto meta = nlohmann::json::parse(meta_file);
  EXPECT_EQ(meta["phantom"]["kind"], "vessels");
  EXPECT_EQ(meta["k"], 3);
  EXPECT_EQ(meta["noise"]["amplitude_voxels"], 1.0);
  EXPECT_GT(meta["noise"]["flipped_voxels"].get<int>(), 0);
  EXPECT_EQ(meta["rotation"].size(), 3u);
}

TEST(SynthPair, BoundaryNoiseOnlyMovesTheContour) {
  const auto phantom = make_phantom(PhantomKind::Blob, 6);
  PairParams clean = test_params(2, 1.0);
  PairParams noisy = clean;
  noisy.noise.amplitude_voxels = 1.5;
  noisy.noise.seed = 3;
  const SynthPair a = make_phantom_pair(*phantom, clean), b = make_phantom_pair(*phantom, noisy);
  ASSERT_EQ(a.coarse_mask.labels.size(), b.coarse_mask.labels.size());
  std::size_t flipped = 0, far = 0;
  for (std::int64_t k = 0; k < a.coarse_mask.dims[2]; ++k)
    for (std::int64_t j = 0; j < a.coarse_mask.dims[1]; ++j)
      for (std::int64_t i = 0; i < a.coarse_mask.dims[0]; ++i) {
        if (a.coarse_mask.at(i, j, k) == b.coarse_mask.at(i, j, k)) continue;
        ++flipped;
        // A flipped voxel has a voxel of the other clean label within ceil(1.5) in its slice.
        bool near = false;
        for (int dj = -2; dj <= 2 && !near; ++dj)
          for (int di = -2; di <= 2 && !near; ++di) {
            const std::int64_t ii = i + di, jj = j + dj;
            if (ii < 0 || jj < 0 || ii >= a.coarse_mask.dims[0] || jj >= a.coarse_mask.dims[1]) continue;
            near = a.coarse_mask.at(ii, jj, k) != a.coarse_mask.at(i, j, k);
          }
        far += !near;
      }
  EXPECT_GT(flipped, 50u);
  EXPECT_EQ(far, 0u);
  EXPECT_EQ(b.meta["noise"]["flipped_voxels"].get<std::size_t>(), flipped);
  EXPECT_NEAR(signed_volume(b.coarse) / signed_volume(a.coarse), 1.0, 0.05);
}

TEST(SynthPair, RejectsAbsurdParameters) {
  const auto phantom = make_phantom(PhantomKind::Sphere, 1);
  PairParams p = test_params();
  p.k = 0;
  EXPECT_THROW(make_phantom_pair(*phantom, p), Error);
  p = test_params();
  p.hr_spacing = -1.0;
  EXPECT_THROW(make_phantom_pair(*phantom, p), Error);
  p = test_params();
  p.hr_spacing = 0.05;  // ~10^9 voxels for this phantom: refused before allocating
  p.margin_mm = 100.0;
  try {
    make_phantom_pair(*phantom, p);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::TooLarge);
  }
}
