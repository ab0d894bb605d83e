// Fault injection against a live medmeshd (reliability issue): the model file deleted or corrupted
// after start, no writable temporary directory and a disk that refuses writes, a SIGKILL and a
// restart. Work that throws is tested on the worker pool itself (server_units_test.cpp).
#include "server_support.hpp"

namespace medmesh::test {
namespace {

const std::string& small_mesh() {
  static const std::string ply = as_string(io::write_mesh(staircase_sphere(8.0), io::MeshFormat::Ply));
  return ply;
}

httplib::Result optimize(Medmeshd& server, const std::string& body, const std::string& type,
                         const std::string& query = "") {
  return server.client().Post(("/v1/optimize" + query).c_str(), body, type.c_str());
}

// Models are loaded once: what happens to the file afterwards does not reach running requests.
TEST(ServerFaults, AModelFileDeletedOrCorruptedAfterStartChangesNothing) {
  const auto dir = temp_dir() / ("faults-models-" + std::to_string(::getpid()));
  const auto model = write_tiny_model(dir);
  Medmeshd server({"--models", dir.string()});
  const auto before = optimize(server, small_mesh(), "application/x-ply");
  ASSERT_TRUE(before);
  ASSERT_EQ(before->status, 200) << before->body;
  const json models = get_json(server, "/v1/models");

  std::ofstream(model, std::ios::trunc) << "{\"format_version\": 1, \"stages\": [";  // corrupted in place
  const auto corrupted = optimize(server, small_mesh(), "application/x-ply");
  ASSERT_EQ(corrupted->status, 200) << corrupted->body;
  EXPECT_EQ(corrupted->body, before->body);
  std::filesystem::remove_all(dir);  // and then gone
  const auto deleted = optimize(server, small_mesh(), "application/x-ply");
  ASSERT_EQ(deleted->status, 200) << deleted->body;
  EXPECT_EQ(deleted->body, before->body);
  EXPECT_EQ(deleted->get_header_value("X-Medmesh-Model-Checksum"),
            before->get_header_value("X-Medmesh-Model-Checksum"));
  EXPECT_EQ(get_json(server, "/v1/models"), models);
  EXPECT_EQ(server.client().Get("/readyz")->status, 200);

  // A restart with the folder gone fails fast and says why, instead of serving without a model.
  Medmeshd restarted({"--models", dir.string()}, /*wait_ready=*/false);
  EXPECT_EQ(restarted.wait_exit(30), 3) << restarted.log();
  EXPECT_NE(restarted.log().find(dir.filename().string()), std::string::npos) << restarted.log();
}

// Nothing of an upload goes to disk: with $TMPDIR pointing nowhere and every file write past
// 1 MiB refused (RLIMIT_FSIZE, as a full disk would), each input type gives the same bytes as an
// unhindered server. The gzip NIfTI inflates to more than that limit.
TEST(ServerFaults, NoTemporaryDirectoryAndAFullDiskChangeNoResult) {
  const MaskVolume mask = sphere_mask(20.0, 1, Vec3(80, 80, 80), 160);  // 160 × 160 × 64 voxels
  const std::string nii_gz = nifti_bytes(mask, "faults.nii.gz");
  ASSERT_GT(mask.num_voxels(), std::size_t{1} << 20);
  const std::string drc = as_string(io::write_mesh(staircase_sphere(8.0), io::MeshFormat::Draco));
  const std::vector<std::pair<std::string, std::string>> inputs{
      {nii_gz, "application/gzip"},
      {nifti_bytes(sphere_mask(10.0), "faults.nii"), "application/x-nifti"},
      {small_mesh(), "application/x-ply"},
      {drc, "application/x-draco"}};
  const std::vector<std::string> args{"--models", tiny_models_dir().string(), "--workers",
                                      "1",        "--threads-per-job",        "1"};
  Medmeshd plain(args);
  Medmeshd hindered(args, true,
                    LaunchFaults{.environment = {"TMPDIR=/nonexistent/medmesh-tmp"}, .max_file_bytes = 1 << 20});
  for (const auto& [body, type] : inputs) {
    SCOPED_TRACE(type);
    const auto expected = optimize(plain, body, type, "?pipeline=cascade");
    const auto got = optimize(hindered, body, type, "?pipeline=cascade");
    ASSERT_TRUE(expected && got);
    ASSERT_EQ(expected->status, 200) << expected->body;
    ASSERT_EQ(got->status, 200) << got->body;
    EXPECT_EQ(got->body, expected->body);
  }
  EXPECT_TRUE(hindered.running());
}

// SIGKILL: the in-memory jobs are gone with the process (documented: the embedded store forgets
// them; Redis keeps them), and a restart on the same folders is clean and answers at once.
TEST(ServerFaults, AKilledServerRestartsCleanAndSaysItsJobsAreGone) {
  std::string id;
  {
    Medmeshd first({"--models", tiny_models_dir().string()});
    const auto created = first.client().Post("/v1/jobs", small_mesh(), "application/x-ply");
    ASSERT_EQ(created->status, 202) << created->body;
    id = json::parse(created->body)["id"];
    first.signal(SIGKILL);
    EXPECT_EQ(first.wait_exit(10), 128 + SIGKILL);
  }
  Medmeshd second({"--models", tiny_models_dir().string()});
  EXPECT_EQ(second.client().Get("/readyz")->status, 200);
  const auto gone = second.client().Get(("/v1/jobs/" + id).c_str());
  ASSERT_TRUE(gone);
  EXPECT_EQ(gone->status, 404);
  EXPECT_NE(gone->body.find("never existed or has expired"), std::string::npos) << gone->body;
  const auto fresh = optimize(second, small_mesh(), "application/x-ply");
  ASSERT_EQ(fresh->status, 200) << fresh->body;
}

}  // namespace
}  // namespace medmesh::test
