// Marching Cubes: closed, 2-manifold, outward, deterministic surfaces in world coordinates, with
// volumes, areas and centroids checked against analytic spheres and ellipsoids.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <random>
#include <string>

#include <tbb/task_arena.h>
#include <set>

#include "medmesh/error.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "test_support.hpp"

namespace {
using medmesh::MaskVolume;
using medmesh::Mesh;
using medmesh::Vec3;

struct TopologyReport {
  bool closed_oriented = true;    // every directed edge once, its reverse once
  bool manifold_vertices = true;  // faces around every vertex form one cycle
  bool duplicate_vertices = false;
  bool degenerate_faces = false;
  std::int64_t euler = 0;
};

// Sorted flat arrays rather than maps: the sanitizer build runs these checks on ~100k faces.
TopologyReport check_topology(const Mesh& m) {
  TopologyReport r;
  const auto key = [](std::int64_t a, std::int64_t b) {
    return static_cast<std::uint64_t>(a) << 32 | static_cast<std::uint64_t>(b);
  };
  std::vector<std::uint64_t> directed;
  // Around a vertex v, face (v, a, b) links a -> b; a disc means the links form one single cycle.
  std::vector<std::array<int, 3>> links;
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f)
    for (int e = 0; e < 3; ++e) {
      directed.push_back(key(m.faces(f, e), m.faces(f, (e + 1) % 3)));
      links.push_back({m.faces(f, e), m.faces(f, (e + 1) % 3), m.faces(f, (e + 2) % 3)});
    }
  std::sort(directed.begin(), directed.end());
  if (std::adjacent_find(directed.begin(), directed.end()) != directed.end()) r.closed_oriented = false;
  for (const std::uint64_t d : directed)
    if (!std::binary_search(directed.begin(), directed.end(),
                            key(std::int64_t(d & 0xffffffffu), std::int64_t(d >> 32))))
      r.closed_oriented = false;
  std::sort(links.begin(), links.end());
  std::vector<bool> used(m.num_vertices(), false);
  for (std::size_t b = 0; b < links.size();) {
    std::size_t e = b;
    while (e < links.size() && links[e][0] == links[b][0]) ++e;
    used[static_cast<std::size_t>(links[b][0])] = true;
    std::size_t steps = 0;
    int a = links[b][1];
    do {
      const auto it = std::lower_bound(links.begin() + std::ptrdiff_t(b), links.begin() + std::ptrdiff_t(e),
                                       std::array<int, 3>{links[b][0], a, INT_MIN});
      if (it == links.begin() + std::ptrdiff_t(e) || (*it)[1] != a) {
        steps = 0;
        break;
      }
      a = (*it)[2];
      ++steps;
    } while (a != links[b][1] && steps <= e - b);
    if (steps != e - b) r.manifold_vertices = false;
    b = e;
  }
  if (std::find(used.begin(), used.end(), false) != used.end()) r.manifold_vertices = false;
  std::vector<std::array<double, 3>> positions(m.num_vertices());
  for (Eigen::Index v = 0; v < m.vertices.rows(); ++v)
    positions[v] = {m.vertices(v, 0), m.vertices(v, 1), m.vertices(v, 2)};
  std::sort(positions.begin(), positions.end());
  r.duplicate_vertices = std::adjacent_find(positions.begin(), positions.end()) != positions.end();
  const Eigen::VectorXd areas = medmesh::face_areas(m);
  if (areas.size() > 0 && areas.minCoeff() <= 1e-12) r.degenerate_faces = true;
  r.euler = static_cast<std::int64_t>(m.num_vertices()) - static_cast<std::int64_t>(directed.size() / 2) +
            static_cast<std::int64_t>(m.num_faces());
  return r;
}

void expect_closed_sphere_topology(const Mesh& m) {
  const TopologyReport r = check_topology(m);
  EXPECT_TRUE(r.closed_oriented);
  EXPECT_TRUE(r.manifold_vertices);
  EXPECT_FALSE(r.duplicate_vertices);
  EXPECT_FALSE(r.degenerate_faces);
  EXPECT_EQ(r.euler, 2);
}

bool has_duplicate_faces(const Mesh& m) {
  std::vector<std::array<int, 3>> sorted(m.num_faces());
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
    sorted[f] = {m.faces(f, 0), m.faces(f, 1), m.faces(f, 2)};
    std::sort(sorted[f].begin(), sorted[f].end());
  }
  std::sort(sorted.begin(), sorted.end());
  return std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end();
}

// Closed (each undirected edge in two faces of opposite direction), no duplicate faces, a disc
// around every vertex; the empty string when all hold.
std::string closed_surface_failure(const MaskVolume& v) {
  const Mesh m = medmesh::volume::marching_cubes(v);
  const TopologyReport r = check_topology(m);
  std::string why;
  if (!r.closed_oriented) why += " not closed/oriented;";
  if (!r.manifold_vertices) why += " vertex without a disc;";
  if (has_duplicate_faces(m)) why += " duplicate faces;";
  if (r.degenerate_faces) why += " degenerate faces;";
  return why;
}

// Voxel (i,j,k) is inside when its world centre lies inside the ellipsoid with semi-axes `axes`.
MaskVolume ellipsoid_mask(std::array<std::int64_t, 3> dims, const Eigen::Matrix4d& affine, const Vec3& centre,
                          const Vec3& axes, std::int32_t label = 1) {
  MaskVolume v;
  v.dims = dims;
  v.voxel_to_world = affine;
  v.frame = medmesh::WorldFrame::RAS;
  v.labels.assign(v.num_voxels(), 0);
  for (std::int64_t k = 0; k < dims[2]; ++k)
    for (std::int64_t j = 0; j < dims[1]; ++j)
      for (std::int64_t i = 0; i < dims[0]; ++i) {
        const Eigen::Vector4d w = affine * Eigen::Vector4d(double(i), double(j), double(k), 1);
        if (((w.head<3>() - centre).array() / axes.array()).matrix().squaredNorm() < 1.0)
          v.labels[v.index(i, j, k)] = label;
      }
  return v;
}

medmesh::volume::MarchingCubesParams params_for(std::optional<std::int32_t> label, std::optional<Vec3> slice) {
  medmesh::volume::MarchingCubesParams p;
  p.label = label;
  p.slice_direction = slice;
  return p;
}

Eigen::Matrix4d affine_from(const Eigen::Matrix3d& linear, const Vec3& origin) {
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity();
  a.topLeftCorner<3, 3>() = linear;
  a.block<3, 1>(0, 3) = origin;
  return a;
}

TEST(MarchingCubes, SingleVoxelIsAClosedOctahedronAroundItsCentre) {
  MaskVolume v;
  v.dims = {1, 1, 1};
  v.labels = {1};
  const Mesh m = medmesh::volume::marching_cubes(v);
  EXPECT_EQ(m.num_vertices(), 6u);
  EXPECT_EQ(m.num_faces(), 8u);
  expect_closed_sphere_topology(m);
  EXPECT_NEAR(medmesh::signed_volume(m), 1.0 / 6.0, 1e-12);  // octahedron with vertices at ±0.5
}

TEST(MarchingCubes, EveryCaseOfATwoByTwoBlockIsClosedAndOriented) {
  // All 256 configurations of a 2x2x2 mask: covers every cube case, including ambiguous faces.
  for (int cs = 1; cs < 256; ++cs) {
    MaskVolume v;
    v.dims = {2, 2, 2};
    v.labels.resize(8);
    for (int c = 0; c < 8; ++c) v.labels[static_cast<std::size_t>(c)] = (cs >> c) & 1;
    const Mesh m = medmesh::volume::marching_cubes(v);
    const TopologyReport r = check_topology(m);
    EXPECT_TRUE(r.closed_oriented) << "case " << cs;
    EXPECT_TRUE(r.manifold_vertices) << "case " << cs;
    EXPECT_FALSE(r.duplicate_vertices) << "case " << cs;
    EXPECT_FALSE(r.degenerate_faces) << "case " << cs;
    EXPECT_GT(medmesh::signed_volume(m), 0) << "case " << cs;
  }
}

TEST(MarchingCubes, EveryCaseOfTwoCubesSharingAFaceIsClosedWithoutDuplicates) {
  // All 4096 masks of a 3x2x2 block, and its two rotations: every cube case meets every other
  // across a shared face in each direction, where in-face triangles would duplicate.
  const std::array<std::array<std::int64_t, 3>, 3> shapes{{{3, 2, 2}, {2, 3, 2}, {2, 2, 3}}};
  for (const auto& dims : shapes)
    for (int bits = 1; bits < 4096; ++bits) {
      MaskVolume v;
      v.dims = dims;
      v.labels.resize(12);
      for (int c = 0; c < 12; ++c) v.labels[static_cast<std::size_t>(c)] = (bits >> c) & 1;
      const std::string why = closed_surface_failure(v);
      ASSERT_TRUE(why.empty()) << dims[0] << "x" << dims[1] << "x" << dims[2] << " mask " << bits << ":" << why;
    }
}

TEST(MarchingCubes, RandomThreeByThreeBlocksAreClosedWithoutDuplicates) {
  std::mt19937_64 rng(20261213);
  for (int trial = 0; trial < 20000; ++trial) {
    MaskVolume v;
    v.dims = {3, 3, 3};
    const std::uint64_t bits = rng();
    v.labels.resize(27);
    for (int c = 0; c < 27; ++c) v.labels[static_cast<std::size_t>(c)] = static_cast<std::int32_t>((bits >> c) & 1);
    if (std::none_of(v.labels.begin(), v.labels.end(), [](std::int32_t l) { return l != 0; })) continue;
    const std::string why = closed_surface_failure(v);
    ASSERT_TRUE(why.empty()) << "trial " << trial << " mask " << (bits & ((1u << 27) - 1)) << ":" << why;
  }
}

TEST(MarchingCubes, FrogHeartMaskGivesAClosedSurface) {
  // This real mask produced two in-face duplicate triangles before loops avoided in-face chords.
  const auto data = medmesh::test::shared_data_dir();
  if (!data) GTEST_SKIP() << "shared data directory not available";
  const auto path = *data / "real" / "frog_heart" / "hr_mask.nii.gz";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not available";
  const MaskVolume v = medmesh::volume::read_volume_file(path);
  EXPECT_EQ(closed_surface_failure(v), "");
}

TEST(MarchingCubes, SphereOnAnisotropicGridHasAnalyticVolumeAndCentroid) {
  const Vec3 centre(3.0, -2.0, 10.0);
  const double r = 12.0;
  const Eigen::Matrix4d a = affine_from(Eigen::Vector3d(0.4, 0.5, 0.8).asDiagonal(), Vec3(-12, -16, -8));
  const Mesh m = medmesh::volume::marching_cubes(ellipsoid_mask({80, 72, 45}, a, centre, Vec3::Constant(r)));
  expect_closed_sphere_topology(m);
  const double analytic = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  EXPECT_NEAR(medmesh::signed_volume(m) / analytic, 1.0, 0.01);
  EXPECT_LT((medmesh::test::solid_centroid(m) - centre).norm(), 0.05);
  // A binary-mask surface is stair-stepped: more area than the sphere (about 9 % for MC).
  EXPECT_GT(medmesh::surface_area(m), 4 * std::numbers::pi * r * r * 1.02);
  EXPECT_EQ(m.frame, medmesh::WorldFrame::RAS);
  ASSERT_TRUE(m.slice_direction);
  EXPECT_NEAR((*m.slice_direction - Vec3::UnitZ()).norm(), 0, 1e-12);
}

TEST(MarchingCubes, EllipsoidOnFlippedAndObliqueGridsStaysOutward) {
  const Vec3 centre(-5.0, 7.0, 1.0), axes(14.0, 9.0, 11.0);
  const double analytic = 4.0 / 3.0 * std::numbers::pi * axes.prod();
  const Eigen::Matrix3d rot = (Eigen::AngleAxisd(0.5, Vec3(1, 2, 3).normalized())).toRotationMatrix();
  struct Case {
    const char* name;
    Eigen::Matrix3d linear;
  };
  const Case cases[] = {
      {"flipped", Eigen::Vector3d(-0.5, 0.45, 0.6).asDiagonal()},  // determinant < 0
      {"oblique", rot * Eigen::Vector3d(0.5, 0.5, 0.7).asDiagonal()},
      {"oblique flipped", rot * Eigen::Vector3d(0.5, -0.5, 0.7).asDiagonal()},
  };
  for (const Case& c : cases) {
    // Origin chosen so that the ellipsoid centre sits in the middle of a 72^3 grid.
    const Vec3 origin = centre - c.linear * Vec3::Constant(35.5);
    const Mesh m =
        medmesh::volume::marching_cubes(ellipsoid_mask({72, 72, 72}, affine_from(c.linear, origin), centre, axes));
    SCOPED_TRACE(c.name);
    expect_closed_sphere_topology(m);
    EXPECT_NEAR(medmesh::signed_volume(m) / analytic, 1.0, 0.01);
    EXPECT_LT((medmesh::test::solid_centroid(m) - centre).norm(), 0.05);
  }
}

TEST(MarchingCubes, SignedDistanceFieldGivesAnalyticArea) {
  const Vec3 centre(0.5, 0.2, -0.3);
  const double r = 10.0;
  MaskVolume g;
  g.dims = {48, 48, 48};
  g.voxel_to_world = affine_from(Eigen::Matrix3d::Identity() * 0.5, Vec3::Constant(-12.0));
  std::vector<float> field(g.num_voxels());
  for (std::int64_t k = 0; k < 48; ++k)
    for (std::int64_t j = 0; j < 48; ++j)
      for (std::int64_t i = 0; i < 48; ++i) {
        const Eigen::Vector4d w = g.voxel_to_world * Eigen::Vector4d(double(i), double(j), double(k), 1);
        field[g.index(i, j, k)] = static_cast<float>(r - (w.head<3>() - centre).norm());
      }
  const Mesh m = medmesh::volume::marching_cubes_field(field, g, 0.0);
  expect_closed_sphere_topology(m);
  EXPECT_NEAR(medmesh::surface_area(m) / (4 * std::numbers::pi * r * r), 1.0, 0.01);
  EXPECT_NEAR(medmesh::signed_volume(m) / (4.0 / 3.0 * std::numbers::pi * r * r * r), 1.0, 0.01);
}

// The sides are decided in float (marching_cubes.cpp): a sample equal to float(0.1), which lies
// above the double 0.1, is inside at level 0.1 and outside at level double(float(0.1)).
TEST(MarchingCubes, SidesFollowTheDoubleLevelForFloatSamples) {
  MaskVolume g;
  g.dims = {3, 3, 3};
  g.voxel_to_world = affine_from(Eigen::Matrix3d::Identity(), Vec3::Zero());
  std::vector<float> field(g.num_voxels(), -1.0f);
  field[g.index(1, 1, 1)] = 1.0f;
  field[g.index(2, 1, 1)] = 0.1f;
  ASSERT_GT(double(0.1f), 0.1);
  // Two inside samples side by side: 10 crossing edges; one alone: the octahedron's 6.
  EXPECT_EQ(medmesh::volume::marching_cubes_field(field, g, 0.1).num_vertices(), 10);
  EXPECT_EQ(medmesh::volume::marching_cubes_field(field, g, double(0.1f)).num_vertices(), 6);
  EXPECT_EQ(medmesh::volume::marching_cubes_field(field, g, std::nextafter(double(0.1f), 0.0)).num_vertices(), 10);
}

TEST(MarchingCubes, LabelSelectionAndBorderClosure) {
  // Label 2 fills a box touching the grid border: the padding must close it.
  MaskVolume v;
  v.dims = {6, 5, 4};
  v.voxel_to_world = affine_from(Eigen::Vector3d(1.0, 2.0, 3.0).asDiagonal(), Vec3::Zero());
  v.labels.assign(v.num_voxels(), 2);
  v.labels[v.index(5, 4, 3)] = 1;
  const Mesh m = medmesh::volume::marching_cubes(v, params_for(1, std::nullopt));
  expect_closed_sphere_topology(m);
  EXPECT_NEAR(medmesh::signed_volume(m), 6.0 / 6.0, 1e-9);  // octahedron of one 1x2x3 voxel
  const Mesh all = medmesh::volume::marching_cubes(v);
  expect_closed_sphere_topology(all);
  ASSERT_TRUE(all.slice_direction);
  EXPECT_NEAR((*all.slice_direction - Vec3::UnitZ()).norm(), 0, 1e-12);
  const Mesh given = medmesh::volume::marching_cubes(v, params_for(std::nullopt, Vec3(2, 0, 0)));
  EXPECT_NEAR((*given.slice_direction - Vec3::UnitX()).norm(), 0, 1e-12);
}

TEST(MarchingCubes, EmptyMaskAndAbsentLabelAreUnusable) {
  MaskVolume v;
  v.dims = {4, 4, 4};
  v.labels.assign(64, 0);
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::marching_cubes(v); }), medmesh::ErrorKind::Unusable);
  v.labels[5] = 3;
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::marching_cubes(v, params_for(4, std::nullopt)); }),
            medmesh::ErrorKind::Unusable);
  EXPECT_EQ(
      medmesh::test::thrown_kind([&] { medmesh::volume::marching_cubes_field(std::vector<float>(64, -1.f), v, 0.0); }),
      medmesh::ErrorKind::Unusable);
  v.labels.pop_back();
  EXPECT_EQ(medmesh::test::thrown_kind([&] { medmesh::volume::marching_cubes(v); }),
            medmesh::ErrorKind::InvalidArgument);
}

TEST(MarchingCubes, OutputIsDeterministic) {
  const Eigen::Matrix4d a = affine_from(Eigen::Vector3d(0.7, 0.7, 2.0).asDiagonal(), Vec3::Zero());
  const MaskVolume v = ellipsoid_mask({64, 64, 40}, a, Vec3(22, 20, 40), Vec3(15, 12, 30));
  const Mesh m1 = medmesh::volume::marching_cubes(v), m2 = medmesh::volume::marching_cubes(v);
  EXPECT_EQ(m1.vertices, m2.vertices);
  EXPECT_EQ(m1.faces, m2.faces);
  // Independent of the thread count: slabs are fixed-size and merged in order.
  Mesh serial;
  tbb::task_arena one(1);
  one.execute([&] { serial = medmesh::volume::marching_cubes(v); });
  EXPECT_EQ(serial.vertices, m1.vertices);
  EXPECT_EQ(serial.faces, m1.faces);
}

}  // namespace
