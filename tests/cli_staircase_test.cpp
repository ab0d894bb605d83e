// `medmesh staircase` end to end (issue 3): a thick-slice mask in, one JSON object out with the
// mask's slice axis (or the estimate with `auto`), the labelled PLY, and clean failures.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "medmesh/volume/volume_io.hpp"
#include "test_support.hpp"

namespace medmesh {
namespace {

struct CliResult {
  int status;
  std::string out;
};

CliResult run(const std::string& args) {
  const std::string command = std::string(MEDMESH_CLI_PATH) + " staircase " + args + " 2>/dev/null";
  FILE* pipe = popen(command.c_str(), "r");
  std::string out;
  std::array<char, 4096> buffer;
  while (std::size_t n = std::fread(buffer.data(), 1, buffer.size(), pipe)) out.append(buffer.data(), n);
  const int status = pclose(pipe);
  return {WEXITSTATUS(status), out};
}

// Ellipsoid mask, 1 x 1 mm in-plane, 4 mm slices along the voxel k axis, which the affine turns
// into world y (so the answer differs from every default).
std::filesystem::path thick_slice_mask() {
  MaskVolume mask;
  mask.dims = {48, 44, 14};
  mask.voxel_to_world.setZero();
  mask.voxel_to_world(0, 0) = 1.0;  // i -> x
  mask.voxel_to_world(2, 1) = 1.0;  // j -> z
  mask.voxel_to_world(1, 2) = 4.0;  // k -> y, thick
  mask.voxel_to_world(3, 3) = 1.0;
  mask.frame = WorldFrame::RAS;
  mask.labels.assign(mask.num_voxels(), 0);
  for (std::int64_t k = 0; k < mask.dims[2]; ++k)
    for (std::int64_t j = 0; j < mask.dims[1]; ++j)
      for (std::int64_t i = 0; i < mask.dims[0]; ++i) {
        const Vec3 p((i - 24) / 20.0, (j - 22) / 17.0, (k - 7) * 4.0 / 22.0);
        mask.labels[mask.index(i, j, k)] = p.norm() < 1.0;
      }
  const auto path = test::temp_dir() / "thick.nii.gz";
  volume::write_nifti_file(mask, path);
  return path;
}

TEST(StairsCli, MaskUsesItsSliceAxisAndAutoEstimatesIt) {
  const auto mask = thick_slice_mask();
  const CliResult known = run(mask.string() + " --json");
  ASSERT_EQ(known.status, 0);
  const auto j = nlohmann::json::parse(known.out);
  EXPECT_FALSE(j["estimated"].get<bool>());
  EXPECT_DOUBLE_EQ(j["confidence"].get<double>(), 1.0);
  EXPECT_NEAR(std::abs(j["slice_direction"][1].get<double>()), 1.0, 1e-9);
  EXPECT_GT(j["staircase_vertices"].get<std::size_t>(), 100u);
  EXPECT_EQ(j["face_vertices"].get<std::size_t>() + j["edge_vertices"].get<std::size_t>() +
                j["corner_vertices"].get<std::size_t>(),
            j["vertices"].get<std::size_t>());

  const auto ply = test::temp_dir() / "labels.ply";
  const CliResult estimated = run(mask.string() + " --slice-direction auto --json --out " + ply.string());
  ASSERT_EQ(estimated.status, 0);
  const auto e = nlohmann::json::parse(estimated.out);
  EXPECT_TRUE(e["estimated"].get<bool>());
  EXPECT_GT(std::abs(e["slice_direction"][1].get<double>()), std::cos(3.0 * 3.14159265358979 / 180.0));
  EXPECT_GT(e["confidence"].get<double>(), 0.5);
  std::ifstream file(ply, std::ios::binary);
  std::string head(3, '\0');
  file.read(head.data(), 3);
  EXPECT_EQ(head, "ply");

  const CliResult given = run(mask.string() + " --slice-direction x --json");
  ASSERT_EQ(given.status, 0);
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(given.out)["slice_direction"][0].get<double>(), 1.0);
}

TEST(StairsCli, BadInputsFailWithStatusOne) {
  const auto mask = thick_slice_mask();
  EXPECT_EQ(run(mask.string() + " --slice-direction 0,0,0").status, 1);
  EXPECT_EQ(run(mask.string() + " --slice-direction up").status, 1);
  const auto junk = test::temp_dir() / "junk.ply";
  std::ofstream(junk) << "not a mesh";
  EXPECT_EQ(run(junk.string()).status, 1);
}

}  // namespace
}  // namespace medmesh
