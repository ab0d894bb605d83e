// Exact 2-D distance transform against brute force; shape-based interpolation of a coarsely sliced
// sphere lies closer to the analytic sphere than plain Marching Cubes of the same mask.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "medmesh/error.hpp"
#include "medmesh/volume/distance_transform.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/shape_interpolation.hpp"
#include "test_support.hpp"

namespace {
using medmesh::MaskVolume;
using medmesh::Mesh;
using medmesh::Vec3;

TEST(DistanceTransform, MatchesBruteForceOnAnisotropicPixels) {
  const std::int64_t nx = 23, ny = 17;
  const double sx = 0.7, sy = 1.9;
  std::mt19937 rng(3);
  std::vector<std::uint8_t> feature(nx * ny);
  for (auto& f : feature) f = rng() % 13 == 0;
  const std::vector<double> d = medmesh::volume::squared_distance_transform_2d(feature, nx, ny, sx, sy);
  double worst = 0;
  for (std::int64_t y = 0; y < ny; ++y)
    for (std::int64_t x = 0; x < nx; ++x) {
      double best = INFINITY;
      for (std::int64_t q = 0; q < ny; ++q)
        for (std::int64_t p = 0; p < nx; ++p)
          if (feature[p + nx * q]) best = std::min(best, std::pow((x - p) * sx, 2) + std::pow((y - q) * sy, 2));
      worst = std::max(worst, std::abs(best - d[x + nx * y]));
    }
  EXPECT_LT(worst, 1e-9);
  const std::vector<std::uint8_t> none(nx * ny, 0);
  EXPECT_TRUE(std::isinf(medmesh::volume::squared_distance_transform_2d(none, nx, ny, sx, sy)[5]));
}

TEST(DistanceTransform, SignedDistanceIsPositiveInsideAndClamped) {
  std::vector<std::uint8_t> inside(9 * 9, 0);
  for (int y = 2; y <= 6; ++y)
    for (int x = 2; x <= 6; ++x) inside[x + 9 * y] = 1;
  const std::vector<float> s = medmesh::volume::signed_distance_2d(inside, 9, 9, 1.0, 1.0, 2.5);
  EXPECT_FLOAT_EQ(s[4 + 9 * 4], 2.5f);   // 3 px from the outside, clamped
  EXPECT_FLOAT_EQ(s[2 + 9 * 4], 1.0f);   // boundary pixel
  EXPECT_FLOAT_EQ(s[1 + 9 * 4], -1.0f);  // its outside neighbour: zero level halfway
  EXPECT_FLOAT_EQ(s[0], -2.5f);
}

MaskVolume coarse_sphere(const Vec3& centre, double r, const Eigen::Vector3d& spacing,
                         std::array<std::int64_t, 3> dims) {
  MaskVolume v;
  v.dims = dims;
  v.voxel_to_world.topLeftCorner<3, 3>() = spacing.asDiagonal();
  v.voxel_to_world.block<3, 1>(0, 3) << -5.0, 4.0, 100.0;
  v.frame = medmesh::WorldFrame::LPS;
  v.labels.assign(v.num_voxels(), 0);
  for (std::int64_t k = 0; k < dims[2]; ++k)
    for (std::int64_t j = 0; j < dims[1]; ++j)
      for (std::int64_t i = 0; i < dims[0]; ++i) {
        const Eigen::Vector4d w = v.voxel_to_world * Eigen::Vector4d(double(i), double(j), double(k), 1);
        if ((w.head<3>() - centre).norm() < r) v.labels[v.index(i, j, k)] = 4;
      }
  return v;
}

double mean_sphere_distance(const Mesh& m, const Vec3& c, double r) {
  double sum = 0;
  for (Eigen::Index v = 0; v < m.vertices.rows(); ++v) sum += std::abs((m.vertices.row(v).transpose() - c).norm() - r);
  return sum / double(m.vertices.rows());
}

TEST(ShapeInterpolation, CoarselySlicedSphereIsCloserThanPlainMarchingCubes) {
  const Vec3 centre(10.3, 14.1, 121.5);
  const double r = 11.0;
  const MaskVolume v = coarse_sphere(centre, r, Eigen::Vector3d(0.6, 0.6, 3.0), {56, 52, 14});
  const Mesh plain = medmesh::volume::marching_cubes(v);
  const Mesh interp = medmesh::volume::shape_interpolated_surface(v);
  const double e_plain = mean_sphere_distance(plain, centre, r);
  const double e_interp = mean_sphere_distance(interp, centre, r);
  EXPECT_LT(e_interp, 0.75 * e_plain) << "plain " << e_plain << " interpolated " << e_interp;
  std::printf("mean distance to the sphere: plain MC %.3f mm, shape-interpolated %.3f mm; volume ratio %.4f vs %.4f\n",
              e_plain, e_interp, medmesh::signed_volume(interp) / (4.0 / 3.0 * std::numbers::pi * r * r * r),
              medmesh::signed_volume(plain) / (4.0 / 3.0 * std::numbers::pi * r * r * r));
  const double analytic = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  EXPECT_NEAR(medmesh::signed_volume(interp) / analytic, 1.0, 0.05);
  EXPECT_EQ(interp.frame, medmesh::WorldFrame::LPS);
  ASSERT_TRUE(interp.slice_direction);
  EXPECT_NEAR((*interp.slice_direction - Vec3::UnitZ()).norm(), 0, 1e-12);

  // Closed: every edge shared by two faces.
  std::map<std::pair<int, int>, int> edges;
  for (Eigen::Index f = 0; f < interp.faces.rows(); ++f)
    for (int e = 0; e < 3; ++e) {
      const int p = interp.faces(f, e), q = interp.faces(f, (e + 1) % 3);
      ++edges[{std::min(p, q), std::max(p, q)}];
    }
  for (const auto& [edge, count] : edges) ASSERT_EQ(count, 2);
}

TEST(ShapeInterpolation, FineGridAndErrors) {
  const MaskVolume v = coarse_sphere(Vec3(10, 12, 115), 6.0, Eigen::Vector3d(0.5, 0.5, 2.0), {40, 40, 10});
  medmesh::volume::ShapeInterpolationParams p;
  p.target_spacing_mm = 0.25;
  const medmesh::volume::InterpolatedField f = medmesh::volume::interpolate_slices(v, p);
  // 8 fine steps per 2 mm slab, every 8th fine plane a kept slice, on the coarse pixel centres (the
  // fine grid is cropped to the sphere plus margins: its first sample is some whole coarse voxel).
  EXPECT_EQ((f.geometry.dims[2] - 1) % 8, 0);
  EXPECT_NEAR(f.geometry.spacing()[2], 0.25, 1e-12);
  for (int plane = 0; plane < f.geometry.dims[2]; plane += 8) {
    const Eigen::Vector4d coarse =
        v.voxel_to_world.inverse() * f.geometry.voxel_to_world * Eigen::Vector4d(7, 9, plane, 1);
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(coarse[d], std::round(coarse[d]), 1e-9) << plane;
  }
  EXPECT_LT(f.geometry.dims[0], v.dims[0]);  // the sphere's box plus the clamp margin, not the image

  // Where the image ends changes nothing: the same sphere with 0 or 40 more empty pixels around it.
  const auto padded = [&v](std::int64_t pad) {
    MaskVolume out = v;
    out.dims = {v.dims[0] + 2 * pad, v.dims[1] + 2 * pad, v.dims[2]};
    out.voxel_to_world.topRightCorner<3, 1>() -= Vec3(0.5 * double(pad), 0.5 * double(pad), 0);
    out.labels.assign(out.num_voxels(), 0);
    for (std::int64_t k = 0; k < v.dims[2]; ++k)
      for (std::int64_t j = 0; j < v.dims[1]; ++j)
        for (std::int64_t i = 0; i < v.dims[0]; ++i) out.labels[out.index(i + pad, j + pad, k)] = v.at(i, j, k);
    return out;
  };
  const Mesh narrow = medmesh::volume::shape_interpolated_surface(v, p),
             wide = medmesh::volume::shape_interpolated_surface(padded(40), p);
  EXPECT_EQ(narrow.num_faces(), wide.num_faces());
  EXPECT_NEAR(signed_volume(narrow), signed_volume(wide), 1e-9 * signed_volume(narrow));

  // The surface computed row by row is the stored field's, vertex for vertex.
  const Mesh stored = medmesh::volume::marching_cubes_field(f.field, f.geometry, 0.0);
  ASSERT_EQ(stored.num_vertices(), narrow.num_vertices());
  EXPECT_EQ(stored.faces, narrow.faces);
  EXPECT_EQ(stored.vertices, narrow.vertices);

  medmesh::volume::ShapeInterpolationParams absent;
  absent.label = 9;
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::shape_interpolated_surface(v, absent); }),
            medmesh::ErrorKind::Unusable);
  medmesh::volume::ShapeInterpolationParams tiny;
  tiny.max_field_voxels = 1000;
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::shape_interpolated_surface(v, tiny); }),
            medmesh::ErrorKind::TooLarge);
}

}  // namespace
