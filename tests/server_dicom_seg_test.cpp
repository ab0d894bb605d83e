// medmeshd with DICOM SEG uploads: application/dicom (and sniffed octet-stream) on /v1/optimize and
// /v1/jobs; overlapping segments come back as separate surfaces labelled with their Segment
// Numbers, in LPS unless frame=ras; the PACS hook's STL job; malformed SEGs as 4xx problems; no
// patient identifier in the logs.
#include "dicom_seg_fixture.hpp"
#include "server_support.hpp"

namespace medmesh::test {
namespace {

class ServerDicomSeg : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto dir = temp_dir() / "seg-models";
    write_tiny_model(dir);
    server_ = new Medmeshd({"--models", dir.string(), "--workers", "1"});
    contract_ = new Contract();
    fixture_ = new SegFixture();
    centre_ = new Vec3(fixture_->world(41, 23, 6));
    // Segment 1 "head" (r 13 mm) holds segment 2 "brain" (r 7 mm): SegmentsOverlap YES.
    for (const auto& [segment, r] : {std::pair<std::uint16_t, double>{1, 13.0}, {2, 7.0}})
      fixture_->add_segment(segment, 0, 12, [r = r](int i, int j, int k) -> std::uint8_t {
        return (fixture_->world(i, j, k) - *centre_).norm() <= r;
      });
    seg_ = new std::string(write_seg(*fixture_));
  }
  static void TearDownTestSuite() {
    delete server_;
    delete contract_;
    delete fixture_;
    delete centre_;
    delete seg_;
  }
  static httplib::Result post(const std::string& target, const std::string& body, const std::string& type) {
    return server_->client().Post(target.c_str(), body, type.c_str());
  }
  // Mean position and mean distance from the ball centre of the vertices with `label` (all: -1).
  static std::pair<Vec3, double> where(const Mesh& m, const std::vector<std::int32_t>& labels, std::int32_t label,
                                       const Vec3& centre) {
    Vec3 sum = Vec3::Zero();
    double distance = 0;
    std::size_t n = 0;
    for (Eigen::Index v = 0; v < m.vertices.rows(); ++v) {
      if (label >= 0 && labels[static_cast<std::size_t>(v)] != label) continue;
      sum += m.vertices.row(v).transpose();
      distance += (m.vertices.row(v).transpose() - centre).norm();
      ++n;
    }
    return {sum / double(std::max<std::size_t>(n, 1)), distance / double(std::max<std::size_t>(n, 1))};
  }

  static inline Medmeshd* server_ = nullptr;
  static inline Contract* contract_ = nullptr;
  static inline SegFixture* fixture_ = nullptr;
  static inline Vec3* centre_ = nullptr;
  static inline std::string* seg_ = nullptr;
};

TEST_F(ServerDicomSeg, SegmentsAreLabelledSurfacesInLps) {
  const auto res = post("/v1/optimize", *seg_, "application/dicom");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  contract_->check("POST", "/v1/optimize", res);
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/x-draco");
  EXPECT_EQ(res->get_header_value("X-Medmesh-Frame"), "LPS");
  EXPECT_EQ(res->get_header_value("X-Medmesh-Labels"), "1,2");
  const Mesh mesh = decode_any(res->body);
  const std::vector<std::int32_t> labels = draco_labels(res->body);
  ASSERT_EQ(labels.size(), mesh.num_vertices());
  EXPECT_EQ(std::set<std::int32_t>(labels.begin(), labels.end()), (std::set<std::int32_t>{1, 2}));
  const auto [head_mean, head_r] = where(mesh, labels, 1, *centre_);
  const auto [brain_mean, brain_r] = where(mesh, labels, 2, *centre_);
  EXPECT_LT((head_mean - *centre_).norm(), 0.5) << head_mean.transpose() << " vs " << centre_->transpose();
  EXPECT_LT((brain_mean - *centre_).norm(), 0.5) << brain_mean.transpose();
  EXPECT_NEAR(head_r, 13.0, 1.0);  // the head is whole: the brain is not cut out of it
  EXPECT_NEAR(brain_r, 7.0, 1.0);

  // labels=all says the same; the bytes are sniffed without a declared type.
  const auto all = post("/v1/optimize?labels=all", *seg_, "application/octet-stream");
  ASSERT_TRUE(all);
  ASSERT_EQ(all->status, 200) << all->body;
  EXPECT_EQ(draco_labels(all->body), labels);

  // One segment, and the RAS frame on request (x and y negated).
  const auto brain = post("/v1/optimize?label=2&frame=ras", *seg_, "application/dicom");
  ASSERT_TRUE(brain);
  ASSERT_EQ(brain->status, 200) << brain->body;
  EXPECT_EQ(brain->get_header_value("X-Medmesh-Frame"), "RAS");
  EXPECT_EQ(brain->get_header_value("X-Medmesh-Labels"), "2");
  const Vec3 ras_centre(-centre_->x(), -centre_->y(), centre_->z());
  const auto [ras_mean, ras_r] = where(decode_any(brain->body), {}, -1, ras_centre);
  EXPECT_LT((ras_mean - ras_centre).norm(), 0.5) << ras_mean.transpose();
  EXPECT_NEAR(ras_r, 7.0, 1.0);

  // Segment contents and patient identifiers stay out of the logs.
  const std::string log = server_->log();
  EXPECT_EQ(log.find("Fixture^Patient"), std::string::npos);
  EXPECT_EQ(log.find("FIXTURE-PATIENT-ID"), std::string::npos);
}

// What the Orthanc hook sends: the instance file to /v1/jobs, all segments in one LPS STL.
TEST_F(ServerDicomSeg, PacsHookJobGivesOneStlOfAllSegments) {
  const auto created = post("/v1/jobs?format=stl&frame=lps&labels=all", *seg_, "application/dicom");
  ASSERT_TRUE(created);
  ASSERT_EQ(created->status, 202) << created->body;
  const std::string id = json::parse(created->body).value("id", "");
  const json done = poll(*server_, id, finished);
  ASSERT_EQ(done.value("state", ""), "succeeded") << done.dump();
  const auto result = server_->client().Get(("/v1/jobs/" + id + "/result").c_str());
  ASSERT_TRUE(result);
  ASSERT_EQ(result->status, 200);
  EXPECT_EQ(result->get_header_value("Content-Type"), "model/stl");
  EXPECT_EQ(result->get_header_value("X-Medmesh-Frame"), "LPS");
  EXPECT_EQ(result->get_header_value("X-Medmesh-Labels"), "1,2");
  const Mesh stl = decode_any(result->body);
  std::size_t near_head = 0, near_brain = 0;
  for (Eigen::Index v = 0; v < stl.vertices.rows(); ++v) {
    const double r = (stl.vertices.row(v).transpose() - *centre_).norm();
    near_head += std::abs(r - 13.0) < 2.0;
    near_brain += std::abs(r - 7.0) < 2.0;
  }
  EXPECT_EQ(near_head + near_brain, stl.num_vertices());
  EXPECT_GT(near_brain, stl.num_vertices() / 10);
  EXPECT_GT(near_head, stl.num_vertices() / 3);
}

TEST_F(ServerDicomSeg, MalformedSegmentationsAreProblems) {
  const std::string no_groups =
      write_seg(*fixture_, [](DcmDataset& d) { d.findAndDeleteElement(DCM_PerFrameFunctionalGroupsSequence); });
  const auto missing = post("/v1/optimize", no_groups, "application/dicom");
  expect_problem(*contract_, missing, 400, "/v1/optimize", "POST");
  EXPECT_NE(json::parse(missing->body, nullptr, false).value("detail", "").find("Per-frame Functional Groups"),
            std::string::npos)
      << missing->body;

  const auto ct = post("/v1/optimize", write_ct_like(), "application/dicom");
  expect_problem(*contract_, ct, 415, "/v1/optimize", "POST");
  EXPECT_NE(ct->body.find("not a Segmentation"), std::string::npos) << ct->body;

  const auto truncated = post("/v1/jobs", seg_->substr(0, seg_->size() / 2), "application/dicom");
  ASSERT_TRUE(truncated);
  if (truncated->status == 202) {  // decoding happens in the job: the failure is its state
    const json done = poll(*server_, json::parse(truncated->body).value("id", ""), finished);
    EXPECT_EQ(done.value("state", ""), "failed") << done.dump();
  } else {
    expect_problem(*contract_, truncated, 400, "/v1/jobs", "POST");
  }

  expect_problem(*contract_, post("/v1/optimize?label=7", *seg_, "application/dicom"), 422, "/v1/optimize", "POST");
  // Declared DICOM, sent NIfTI.
  expect_problem(*contract_, post("/v1/optimize", nifti_bytes(sphere_mask(5.0)), "application/dicom"), 415,
                 "/v1/optimize", "POST");
  EXPECT_EQ(server_->client().Get("/healthz")->status, 200);
}

}  // namespace
}  // namespace medmesh::test
