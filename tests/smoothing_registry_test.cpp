// The name → filter table: every filter runs through apply_filter, overrides are validated, and
// the progress callback can cancel.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "filters_test_meshes.hpp"
#include "medmesh/smoothing/smoothing_registry.hpp"
#include "test_support.hpp"

namespace medmesh::smoothing {
namespace {

const FilterInfo& info(const std::string& name) {
  for (const auto& f : available_filters())
    if (f.name == name) return f;
  throw std::runtime_error("no filter " + name);
}

TEST(FilterRegistry, ListsEveryFilterWithItsPaperDefaults) {
  std::vector<std::string> names;
  for (const auto& f : available_filters()) names.push_back(f.name);
  EXPECT_EQ(names, (std::vector<std::string>{"laplacian", "laplacian-cot", "taubin", "hc", "hc-cot", "unilateral",
                                             "bilateral", "windowed-sinc", "staircase-laplacian"}));
  EXPECT_EQ(info("staircase-laplacian").defaults.at("iterations"), 5);
  EXPECT_EQ(info("taubin").defaults.at("lambda"), 0.5);
  EXPECT_EQ(info("taubin").defaults.at("mu"), -0.53);
  EXPECT_EQ(info("taubin").defaults.at("iterations"), 30);
  EXPECT_EQ(info("hc").defaults.at("beta"), 0.2);
  EXPECT_EQ(info("hc").defaults.at("alpha"), 0.0);
  EXPECT_EQ(info("unilateral").defaults.at("threshold"), 0.5);
  EXPECT_EQ(info("unilateral").defaults.at("iterations"), 20);
  EXPECT_EQ(info("unilateral").defaults.at("vertex_iterations"), 50);
  EXPECT_EQ(info("bilateral").defaults.at("sigma_s"), 0.35);
  EXPECT_EQ(info("bilateral").defaults.at("vertex_iterations"), 10);
  EXPECT_EQ(info("windowed-sinc").defaults.at("pass_band"), 0.1);
  EXPECT_EQ(info("windowed-sinc").defaults.at("normalize_coordinates"), 1.0);
  EXPECT_TRUE(info("laplacian-cot").defaults.count("c_max"));
  EXPECT_FALSE(info("laplacian").defaults.count("c_max"));
}

TEST(FilterRegistry, EveryFilterLowersTheNormalErrorOfANoisySphere) {
  for (const auto& f : available_filters()) {
    Mesh m = test::icosphere(1.0, 3);
    test::add_normal_noise(m, 0.2 * mean_edge_length(m), 4);
    const double before = test::sphere_normal_error_deg(m);
    std::vector<double> fractions;
    apply_filter(m, f.name, {}, Progress([&](std::string_view stage, double fraction) {
                   EXPECT_EQ(stage, f.name);
                   fractions.push_back(fraction);
                   return true;
                 }));
    const double after = test::sphere_normal_error_deg(m);
    // The staircase-sensitive Laplacian acts only near staircases; a noisy sphere has none.
    if (f.name == "staircase-laplacian")
      EXPECT_LE(after, before) << f.name;
    else
      EXPECT_LT(after, 0.6 * before) << f.name;
    ASSERT_GE(fractions.size(), 2u) << f.name;
    EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end())) << f.name;
    EXPECT_NEAR(fractions.back(), 1.0, 1e-12) << f.name;
  }
}

TEST(FilterRegistry, OverridesChangeTheResult) {
  Mesh a = test::icosphere(1.0, 3), b = a;
  test::add_normal_noise(a, 0.01, 2);
  test::add_normal_noise(b, 0.01, 2);
  apply_filter(a, "laplacian", {{"iterations", 1}});
  apply_filter(b, "laplacian", {{"iterations", 20}});
  EXPECT_GT(signed_volume(a), signed_volume(b));
  Mesh c = test::icosphere(1.0, 2);
  const Positions before = c.vertices;
  apply_filter(c, "taubin", {{"iterations", 0}});
  EXPECT_EQ(c.vertices, before);
}

TEST(FilterRegistry, UnknownNamesAndAbsurdValuesAreInvalidArguments) {
  Mesh m = test::icosphere(1.0, 1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::pair<std::string, FilterOverrides>> bad = {
      {"laplacian", {{"iterations", -1}}},
      {"laplacian", {{"iterations", 100001}}},
      {"laplacian", {{"iterations", 2.5}}},
      {"laplacian", {{"lambda", 0}}},
      {"laplacian", {{"lambda", nan}}},
      {"laplacian", {{"c_max", 10}}},
      {"taubin", {{"mu", 0.5}}},
      {"taubin", {{"pass_band", 0.1}}},
      {"windowed-sinc", {{"pass_band", 0}}},
      {"windowed-sinc", {{"pass_band", 2}}},
      {"windowed-sinc", {{"pass_band", -0.1}}},
      {"unilateral", {{"threshold", 1}}},
      {"unilateral", {{"threshold", -1}}},
      {"bilateral", {{"sigma_s", 0}}},
      {"hc", {{"beta", 1.5}}},
      {"hc-cot", {{"fix_boundary", 2}}},
  };
  for (const auto& [name, overrides] : bad)
    EXPECT_EQ(test::thrown_kind([&] { apply_filter(m, name, overrides); }), ErrorKind::InvalidArgument)
        << name << " " << overrides.begin()->first << " = " << overrides.begin()->second;
  EXPECT_EQ(test::thrown_kind([&] { apply_filter(m, "no-such-filter"); }), ErrorKind::InvalidArgument);
  EXPECT_EQ(test::thrown_kind([&] {
              apply_filter(m, "staircase-laplacian", {{"local_floor", 2}});
            }),
            ErrorKind::InvalidArgument);
  // Edge values inside the ranges are accepted.
  apply_filter(m, "unilateral", {{"threshold", -0.99}, {"iterations", 1}});
  apply_filter(m, "windowed-sinc", {{"pass_band", 1.99}, {"iterations", 2}});
}

TEST(FilterRegistry, StaircaseLaplacianSmoothsAThickSliceVoxelSphere) {
  // Terraces one 2.5 mm slice thick: detection finds the slice axis, the filter removes the steps.
  Mesh m = test::voxel_sphere(8.0, Vec3(1.0, 1.0, 2.5));
  const double before = test::sphere_normal_error_deg(m);
  const double volume = signed_volume(m);
  apply_filter(m, "staircase-laplacian");
  EXPECT_LT(test::sphere_normal_error_deg(m), 0.6 * before);
  EXPECT_NEAR(signed_volume(m) / volume, 1.0, 0.02);
}

TEST(FilterRegistry, EmptyMeshIsUnusable) {
  Mesh empty;
  EXPECT_EQ(test::thrown_kind([&] { apply_filter(empty, "taubin"); }), ErrorKind::Unusable);
}

TEST(FilterRegistry, ProgressCallbackCancels) {
  for (const auto& f : available_filters()) {
    Mesh m = test::icosphere(1.0, 2);
    int calls = 0;
    const Progress cancel_after_two([&](std::string_view, double) { return ++calls <= 2; });
    EXPECT_EQ(test::thrown_kind([&] { apply_filter(m, f.name, {}, cancel_after_two); }), ErrorKind::Cancelled)
        << f.name;
    EXPECT_EQ(calls, 3) << f.name;
  }
}

}  // namespace
}  // namespace medmesh::smoothing
