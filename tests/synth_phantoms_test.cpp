#include <gtest/gtest.h>

#include <cmath>

#include "medmesh/error.hpp"
#include "medmesh/synth/phantom_sampling.hpp"
#include "medmesh/synth/phantoms.hpp"
#include "medmesh/synth/random.hpp"

using namespace medmesh;
using namespace medmesh::synth;

namespace {
const PhantomKind kAllKinds[] = {PhantomKind::Blob,  PhantomKind::Vessels, PhantomKind::Bone,
                                 PhantomKind::Sheet, PhantomKind::Torus,   PhantomKind::Sphere};
}

TEST(SynthPhantoms, InsideNegativeFarAwayPositive) {
  for (PhantomKind kind : kAllKinds)
    for (std::uint64_t seed : {0u, 1u, 17u}) {
      const auto phantom = make_phantom(kind, seed);
      const Box box = phantom->bounds();
      const Vec3 inside = phantom->interior_point();
      EXPECT_LT(phantom->eval(inside), -0.5) << to_string(kind) << " seed " << seed;
      EXPECT_TRUE((inside.array() > box.min.array()).all() && (inside.array() < box.max.array()).all());
      const Vec3 far = box.max + Vec3(50, 40, 30);
      EXPECT_GT(phantom->eval(far), 1.0) << to_string(kind);
      // Every bounding-box corner is outside: the box contains the shape with room to spare.
      EXPECT_GT(phantom->eval(box.min), 0.0) << to_string(kind);
      EXPECT_GT(phantom->eval(box.max), 0.0) << to_string(kind);
    }
}

TEST(SynthPhantoms, InsideRegionLiesWithinBoundsAndTightBounds) {
  for (PhantomKind kind : kAllKinds) {
    const auto phantom = rotate_phantom(make_phantom(kind, 3), Rng(3).rotation());
    const Box loose = phantom->bounds();
    const Box tight = tight_bounds(*phantom, 1.0);
    EXPECT_TRUE((tight.min.array() >= loose.min.array()).all() && (tight.max.array() <= loose.max.array()).all());
    const Vec3 pad = Vec3::Constant(4.0);
    const MaskVolume grid = grid_around({loose.min - pad, loose.max + pad}, 0.8, 0.0);
    const std::vector<float> f = sample_phantom(*phantom, grid);
    std::size_t inside = 0, escaped = 0, escaped_tight = 0;
    auto within = [](const Vec3& p, const Box& b) {
      return (p.array() >= b.min.array()).all() && (p.array() <= b.max.array()).all();
    };
    for (std::int64_t k = 0; k < grid.dims[2]; ++k)
      for (std::int64_t j = 0; j < grid.dims[1]; ++j)
        for (std::int64_t i = 0; i < grid.dims[0]; ++i) {
          if (f[grid.index(i, j, k)] >= 0.0f) continue;
          ++inside;
          const Vec3 p = (grid.voxel_to_world * Eigen::Vector4d(double(i), double(j), double(k), 1.0)).head<3>();
          escaped += !within(p, loose);
          escaped_tight += !within(p, tight);
        }
    EXPECT_GT(inside, 100u) << to_string(kind);
    EXPECT_EQ(escaped, 0u) << to_string(kind);
    EXPECT_EQ(escaped_tight, 0u) << to_string(kind);
  }
}

TEST(SynthPhantoms, SameSeedSameShapeDifferentSeedDifferentShape) {
  Rng rng(5);
  for (PhantomKind kind : kAllKinds) {
    const auto a = make_phantom(kind, 42), b = make_phantom(kind, 42), c = make_phantom(kind, 43);
    EXPECT_EQ(a->parameters(), b->parameters());
    EXPECT_NE(a->parameters(), c->parameters());
    const Vec3 p = a->interior_point() + Vec3(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3));
    EXPECT_EQ(a->eval(p), b->eval(p));
    EXPECT_NE(a->eval(p), c->eval(p));
  }
}

// |∇f| ≈ 1 near the surface: the reference accuracy and Newton projection depend on it.
TEST(SynthPhantoms, SignedDistanceLikeNearSurface) {
  for (PhantomKind kind : kAllKinds) {
    const auto phantom = make_phantom(kind, 11);
    const MaskVolume grid = grid_around(phantom->bounds(), 0.7, 1.0);
    const std::vector<float> f = sample_phantom(*phantom, grid);
    std::size_t near = 0, good = 0;
    for (std::int64_t k = 0; k < grid.dims[2]; ++k)
      for (std::int64_t j = 0; j < grid.dims[1]; ++j)
        for (std::int64_t i = 0; i < grid.dims[0]; ++i) {
          if (std::abs(f[grid.index(i, j, k)]) > 0.5f) continue;
          const Vec3 p = (grid.voxel_to_world * Eigen::Vector4d(double(i), double(j), double(k), 1.0)).head<3>();
          const double g = phantom_gradient(*phantom, p).norm();
          ++near;
          good += g > 0.7 && g < 1.3;
        }
    ASSERT_GT(near, 100u) << to_string(kind);
    EXPECT_GT(double(good) / double(near), 0.95) << to_string(kind);
  }
}

TEST(SynthPhantoms, VesselTreeTapersToOneMillimetre) {
  for (std::uint64_t seed : {0u, 4u, 9u}) {
    const auto vessels = make_phantom(PhantomKind::Vessels, seed);
    const auto params = vessels->parameters();
    EXPECT_NEAR(params["min_radius_mm"].get<double>(), 1.0, 0.05);
    EXPECT_GE(params["root_radius_mm"].get<double>(), 3.0);
    EXPECT_GE(params["branches"].get<int>(), 5);
    // At a terminal tip the tube really is ~1 mm in radius: f at the axis end point is -r.
    int tips = 0;
    for (const auto& piece : params["pieces"]) {
      if (piece["r2"].get<double>() > 1.0 + 1e-9) continue;
      const Vec3 tip(piece["b"][0], piece["b"][1], piece["b"][2]);
      const Vec3 a(piece["a"][0], piece["a"][1], piece["a"][2]);
      const Vec3 side = (tip - a).unitOrthogonal();
      EXPECT_NEAR(vessels->eval(tip), -1.0, 0.25);
      EXPECT_NEAR(vessels->eval(tip + 1.0 * side), 0.0, 0.25);
      ++tips;
    }
    EXPECT_GE(tips, 2);
  }
}

TEST(SynthPhantoms, KnownVolumesAndKinds) {
  const auto torus = make_phantom(PhantomKind::Torus, 2);
  const auto p = torus->parameters();
  const double pi = 3.14159265358979323846;
  EXPECT_DOUBLE_EQ(*torus->analytic_volume(),
                   2 * pi * pi * p["major_radius_mm"].get<double>() * std::pow(p["minor_radius_mm"].get<double>(), 2));
  EXPECT_FALSE(make_phantom(PhantomKind::Blob, 2)->analytic_volume().has_value());
  for (PhantomKind kind : kAllKinds) EXPECT_EQ(parse_phantom_kind(to_string(kind)), kind);
  try {
    parse_phantom_kind("liver");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
  }
  EXPECT_EQ(default_phantom_kinds().size(), 5u);
}

TEST(SynthPhantoms, RotationMovesShapeRigidly) {
  Rng rng(8);
  const Eigen::Matrix3d r = rng.rotation();
  auto rotated = rotate_phantom(make_phantom(PhantomKind::Bone, 6), r);
  const auto plain = make_phantom(PhantomKind::Bone, 6);
  const Box b = plain->bounds();
  const Vec3 pivot = 0.5 * (b.min + b.max);
  for (int i = 0; i < 20; ++i) {
    const Vec3 p = pivot + Vec3(rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-20, 20));
    EXPECT_NEAR(rotated->eval(r * (p - pivot) + pivot), plain->eval(p), 1e-9);
  }
  EXPECT_LT(rotated->eval(rotated->interior_point()), -0.5);
  EXPECT_TRUE(rotated->parameters().contains("rotation"));
  try {
    rotate_phantom(make_phantom(PhantomKind::Blob, 1), 2.0 * Eigen::Matrix3d::Identity());
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
  }
}
