// medmeshd over loopback: every input format gives the geometry `medmesh optimize` gives, raw and
// multipart bodies agree, query options act as documented, every error status comes back as
// problem+json listed in proto/openapi.yaml, and bad requests leave the service healthy.
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>

#include "server_support.hpp"

namespace medmesh::test {
namespace {

class ServerApi : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    models_ = new std::filesystem::path(temp_dir() / "api-models");
    model_file_ = new std::filesystem::path(write_tiny_model(*models_));
    server_ = new Medmeshd({"--models", models_->string(), "--workers", "2", "--max-body-mb", "4", "--max-decode-mb",
                            "256", "--cors-origin", "http://viewer.example"});
    contract_ = new Contract();
  }
  static void TearDownTestSuite() {
    delete server_;
    delete contract_;
    delete models_;
    delete model_file_;
  }

  static httplib::Result post(const std::string& target, const std::string& body, const std::string& type,
                              const httplib::Headers& headers = {}) {
    auto c = server_->client();
    return c.Post(target.c_str(), headers, body, type.c_str());
  }

  // `medmesh optimize` on the same file, written as PLY (no quantization).
  static Mesh cli_optimize(const std::filesystem::path& input) {
    const auto out = temp_dir() / (input.stem().string() + "-cli.ply");
    const std::string cmd = std::string(MEDMESH_CLI_PATH) + " optimize '" + input.string() + "' '" + out.string() +
                            "' --model '" + model_file_->string() + "' 2>/dev/null";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return io::read_mesh_file(out);
  }

  static void expect_problem(const httplib::Result& res, int status, const std::string& route,
                             const std::string& method) {
    test::expect_problem(*contract_, res, status, route, method);
  }

  static inline std::filesystem::path* models_ = nullptr;
  static inline std::filesystem::path* model_file_ = nullptr;
  static inline Medmeshd* server_ = nullptr;
  static inline Contract* contract_ = nullptr;
};

// Draco output decodes to the CLI's geometry (up to 16-bit quantization) for every input format.
TEST_F(ServerApi, EveryFormatMatchesTheCli) {
  const Mesh input = staircase_sphere(9.0);
  struct Case {
    std::string name, type;
    std::string body;
  };
  std::vector<Case> cases;
  for (const auto& [ext, type] : std::vector<std::pair<std::string, std::string>>{
           {"drc", "application/x-draco"}, {"ply", "application/x-ply"}, {"obj", "model/obj"}, {"stl", "model/stl"}})
    cases.push_back({"sphere." + ext, type, as_string(io::write_mesh(input, *io::mesh_format_from_name(ext)))});
  cases.push_back({"sphere.nii", "application/x-nifti", nifti_bytes(sphere_mask(9.0), "sphere.nii")});
  cases.push_back({"sphere.nii.gz", "application/gzip", nifti_bytes(sphere_mask(9.0), "sphere.nii.gz")});
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const auto path = temp_dir() / c.name;
    std::ofstream(path, std::ios::binary) << c.body;
    const auto res = post("/v1/optimize", c.body, c.type);
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 200) << res->body;
    contract_->check("POST", "/v1/optimize", res);
    EXPECT_EQ(res->get_header_value("Content-Type"), "application/x-draco");
    EXPECT_EQ(res->get_header_value("X-Medmesh-Model"), "tiny");
    EXPECT_EQ(res->get_header_value("X-Medmesh-Version"), MEDMESH_VERSION);
    EXPECT_EQ(res->get_header_value("X-Medmesh-Model-Checksum").rfind("sha256:", 0), 0u);
    EXPECT_NE(res->get_header_value("Server-Timing").find("cascade;dur="), std::string::npos);
    const Mesh served = decode_any(res->body);
    const Mesh expected = cli_optimize(path);
    EXPECT_EQ(served.num_faces(), expected.num_faces());
    EXPECT_EQ(std::to_string(served.num_faces()), res->get_header_value("X-Medmesh-Faces"));
    // 16 bits over a ~25 mm box: ≤ 0.0004 mm per vertex; 0.002 leaves room for float storage.
    EXPECT_LT(max_vertex_distance(served, expected), 2e-3);
    EXPECT_LT(max_vertex_distance(expected, served), 2e-3);
    const double before = std::stod(res->get_header_value("X-Medmesh-Volume-Before"));
    const double after = std::stod(res->get_header_value("X-Medmesh-Volume-After"));
    EXPECT_NEAR(after, signed_volume(expected), 1e-3 * std::abs(after));
    EXPECT_GT(before, 0.5 * 4.0 / 3.0 * M_PI * 729);
    if (c.name.find(".nii") != std::string::npos) {
      EXPECT_EQ(res->get_header_value("X-Medmesh-Frame"), "RAS");
      EXPECT_EQ(res->get_header_value("X-Medmesh-Slice-Direction"), "0,0,1");  // the 2.5 mm axis
    }
  }
}

TEST_F(ServerApi, MultipartAndRawBodiesGiveTheSameResult) {
  const std::string ply = as_string(io::write_mesh(staircase_sphere(8.0), io::MeshFormat::Ply));
  const auto raw = post("/v1/optimize", ply, "application/octet-stream");
  auto c = server_->client();
  const httplib::MultipartFormDataItems items{{"file", ply, "liver.ply", "application/octet-stream"}};
  const auto multipart = c.Post("/v1/optimize", items);
  ASSERT_TRUE(raw && multipart);
  ASSERT_EQ(raw->status, 200) << raw->body;
  ASSERT_EQ(multipart->status, 200) << multipart->body;
  contract_->check("POST", "/v1/optimize", multipart);
  EXPECT_EQ(raw->body, multipart->body);
  // A multipart part with its own type, and one whose type contradicts its bytes.
  const auto typed = c.Post("/v1/optimize", httplib::MultipartFormDataItems{{"file", ply, "", "application/x-ply"}});
  ASSERT_TRUE(typed);
  EXPECT_EQ(typed->status, 200);
  const auto lying = c.Post("/v1/optimize", httplib::MultipartFormDataItems{{"file", ply, "x.stl", "model/stl"}});
  expect_problem(lying, 415, "/v1/optimize", "POST");
  const auto missing = c.Post("/v1/optimize", httplib::MultipartFormDataItems{{"mesh", ply, "x.ply", ""}});
  expect_problem(missing, 400, "/v1/optimize", "POST");
}

TEST_F(ServerApi, QueryOptions) {
  const Mesh input = staircase_sphere(9.0);
  const std::string drc = as_string(io::write_mesh(input, io::MeshFormat::Draco));
  const auto base = post("/v1/optimize", drc, "application/x-draco");
  ASSERT_TRUE(base);
  ASSERT_EQ(base->status, 200);
  const std::size_t faces = std::stoul(base->get_header_value("X-Medmesh-Faces"));

  const auto ply = post("/v1/optimize?format=ply", drc, "application/x-draco");
  ASSERT_EQ(ply->status, 200);
  EXPECT_EQ(ply->get_header_value("Content-Type"), "application/x-ply");
  EXPECT_EQ(decode_any(ply->body).num_faces(), faces);
  for (const std::string f : {"obj", "stl"}) {
    const auto r = post("/v1/optimize?format=" + f, drc, "application/x-draco");
    ASSERT_EQ(r->status, 200) << f;
    EXPECT_EQ(decode_any(r->body).num_faces(), faces) << f;
  }
  const auto coarse = post("/v1/optimize?quantization=10", drc, "application/x-draco");
  ASSERT_EQ(coarse->status, 200);
  EXPECT_LT(coarse->body.size(), base->body.size());

  const auto zero = post("/v1/optimize?stages=0&slice_direction=z", drc, "application/x-draco");
  ASSERT_EQ(zero->status, 200) << zero->body;
  EXPECT_EQ(zero->get_header_value("X-Medmesh-Slice-Direction"), "0,0,1");
  EXPECT_EQ(zero->get_header_value("X-Medmesh-Slice-Direction-Estimated"), "false");

  const auto half = post("/v1/optimize?decimate=0.5&decimate_error=1", drc, "application/x-draco");
  ASSERT_EQ(half->status, 200) << half->body;
  const Mesh halved = decode_any(half->body);
  EXPECT_LE(halved.num_faces(), faces / 2 + 2);
  EXPECT_GE(halved.num_faces(), faces / 3);
  const Mesh full = decode_any(base->body);
  EXPECT_LT(max_vertex_distance(halved, full), 1.0);  // collapses stay near the surface
  EXPECT_NEAR(std::stod(half->get_header_value("X-Medmesh-Volume-After")), signed_volume(full),
              0.03 * signed_volume(full));
  const auto target = post("/v1/optimize?decimate=500", drc, "application/x-draco");
  ASSERT_EQ(target->status, 200) << target->body;
  EXPECT_LE(std::stoul(target->get_header_value("X-Medmesh-Faces")), faces);

  // Masks: frames and labels.
  MaskVolume two = sphere_mask(7.0, 1, Vec3(12, 20, 20));
  const MaskVolume other = sphere_mask(6.0, 3, Vec3(29, 20, 20));
  for (std::size_t i = 0; i < two.labels.size(); ++i)
    if (other.labels[i]) two.labels[i] = 3;
  const std::string nii = nifti_bytes(two, "two.nii");
  const auto ras = post("/v1/optimize?label=3", nii, "application/x-nifti");
  const auto lps = post("/v1/optimize?label=3&frame=lps", nii, "application/x-nifti");
  ASSERT_EQ(ras->status, 200) << ras->body;
  ASSERT_EQ(lps->status, 200) << lps->body;
  EXPECT_EQ(lps->get_header_value("X-Medmesh-Frame"), "LPS");
  Mesh flipped = decode_any(lps->body);
  flipped.vertices.col(0) *= -1.0;
  flipped.vertices.col(1) *= -1.0;
  EXPECT_LT(max_vertex_distance(flipped, decode_any(ras->body)), 2e-3);
  EXPECT_GT(decode_any(ras->body).vertices.col(0).minCoeff(), 20.0);  // only the label-3 sphere

  const auto all = post("/v1/optimize?labels=all", nii, "application/x-nifti");
  ASSERT_EQ(all->status, 200) << all->body;
  EXPECT_EQ(all->get_header_value("X-Medmesh-Labels"), "1,3");
  const std::vector<std::int32_t> labels = draco_labels(all->body);
  const Mesh both = decode_any(all->body);
  ASSERT_EQ(labels.size(), both.num_vertices());
  for (std::size_t v = 0; v < labels.size(); ++v) {
    ASSERT_TRUE(labels[v] == 1 || labels[v] == 3);
    EXPECT_EQ(labels[v] == 3, both.vertices(static_cast<Eigen::Index>(v), 0) > 20.5) << v;
  }
  expect_problem(post("/v1/optimize?labels=all&format=ply", nii, "application/x-nifti"), 400, "/v1/optimize", "POST");
}

TEST_F(ServerApi, ErrorStatusesAreProblems) {
  const std::string ply = as_string(io::write_mesh(staircase_sphere(6.0), io::MeshFormat::Ply));
  // 400: malformed query, malformed body.
  expect_problem(post("/v1/optimize?stages=two", ply, "application/x-ply"), 400, "/v1/optimize", "POST");
  expect_problem(post("/v1/optimize?colour=red", ply, "application/x-ply"), 400, "/v1/optimize", "POST");
  expect_problem(post("/v1/optimize?stages=9", ply, "application/x-ply"), 400, "/v1/optimize", "POST");
  expect_problem(post("/v1/optimize?model=nope", ply, "application/x-ply"), 400, "/v1/optimize", "POST");
  expect_problem(post("/v1/optimize?label=1", ply, "application/x-ply"), 400, "/v1/optimize", "POST");
  expect_problem(post("/v1/optimize", ply.substr(0, ply.size() * 2 / 3), "application/x-ply"), 400, "/v1/optimize",
                 "POST");
  expect_problem(post("/v1/optimize", "DRACO" + std::string(200, '\x7f'), "application/x-draco"), 400, "/v1/optimize",
                 "POST");
  expect_problem(post("/v1/optimize", "", "application/x-ply"), 400, "/v1/optimize", "POST");
  // 404, 405.
  auto c = server_->client();
  const auto nowhere = c.Get("/v2/nothing");
  expect_problem(nowhere, 404, "", "");
  const auto no_job = c.Get("/v1/jobs/0123456789abcdef0123456789abcdef");
  expect_problem(no_job, 404, "/v1/jobs/{id}", "GET");
  const auto wrong = c.Get("/v1/optimize");
  expect_problem(wrong, 405, "", "");
  EXPECT_EQ(wrong->get_header_value("Allow"), "POST");
  expect_problem(c.Put("/v1/models", "x", "text/plain"), 405, "", "");
  // 411: a chunked upload (no Content-Length), refused from the headers: like the 413 below, the body
  // is not sent, since a client still streaming it when the server closes sees a write error instead.
  const RawResponse chunked = raw_exchange(server_->port(),
                                           "POST /v1/optimize HTTP/1.1\r\nHost: x\r\nContent-Type: "
                                           "application/x-ply\r\nTransfer-Encoding: chunked\r\n\r\n");
  EXPECT_EQ(chunked.status, 411) << chunked.head;
  EXPECT_EQ(json::parse(chunked.body, nullptr, false).value("status", 0), 411) << chunked.body;
  // 413: over --max-body-mb 4, answered from the headers alone (the body is never sent).
  const RawResponse big = raw_exchange(server_->port(),
                                       "POST /v1/optimize HTTP/1.1\r\nHost: x\r\nContent-Type: "
                                       "application/x-ply\r\nContent-Length: 5000000\r\n\r\n");
  EXPECT_EQ(big.status, 413) << big.head;
  EXPECT_EQ(json::parse(big.body, nullptr, false).value("status", 0), 413) << big.body;
  // 415: unknown type, type/bytes mismatch, urlencoded (curl's default), compressed request bodies.
  expect_problem(post("/v1/optimize", ply, "text/plain"), 415, "/v1/optimize", "POST");
  expect_problem(post("/v1/optimize", ply, "model/stl"), 415, "/v1/optimize", "POST");
  expect_problem(post("/v1/optimize", ply, "application/x-www-form-urlencoded"), 415, "/v1/optimize", "POST");
  expect_problem(post("/v1/optimize", ply, "application/x-ply", {{"Content-Encoding", "gzip"}}), 415, "/v1/optimize",
                 "POST");
  expect_problem(post("/v1/optimize", std::string(300, 'z'), "application/octet-stream"), 415, "/v1/optimize", "POST");
  // 422: valid but unusable.
  MaskVolume empty = sphere_mask(5.0);
  std::fill(empty.labels.begin(), empty.labels.end(), 0);
  expect_problem(post("/v1/optimize", nifti_bytes(empty, "empty.nii"), "application/x-nifti"), 422, "/v1/optimize",
                 "POST");
  expect_problem(post("/v1/optimize?label=7", nifti_bytes(sphere_mask(5.0), "one.nii"), "application/x-nifti"), 422,
                 "/v1/optimize", "POST");
  const std::string no_faces =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n";
  expect_problem(post("/v1/optimize", no_faces, "application/x-ply"), 422, "/v1/optimize", "POST");
  // A NIfTI header claiming 2000³ voxels: refused from the header, before any voxel is allocated.
  std::string huge = nifti_bytes(sphere_mask(5.0), "huge.nii");
  for (int axis = 1; axis <= 3; ++axis) {
    const std::int16_t n = 2000;
    std::memcpy(huge.data() + 40 + 2 * axis, &n, 2);  // dim[axis] of the NIfTI-1 header
  }
  expect_problem(post("/v1/optimize", huge, "application/x-nifti"), 413, "/v1/optimize", "POST");
  // After all of that the service still answers and still optimises.
  EXPECT_EQ(c.Get("/healthz")->status, 200);
  EXPECT_EQ(post("/v1/optimize", ply, "application/x-ply")->status, 200);
}

// A huge Content-Length with Expect: 100-continue is refused before any body byte is sent.
TEST_F(ServerApi, TooLargeIsDecidedBeforeTheBody) {
  const RawResponse r = raw_exchange(server_->port(),
                                     "POST /v1/optimize HTTP/1.1\r\nHost: x\r\nContent-Type: "
                                     "application/x-ply\r\nContent-Length: 100000000000\r\n"
                                     "Expect: 100-continue\r\n\r\n");
  EXPECT_EQ(r.status, 413) << r.head;
  EXPECT_NE(r.head.find("application/problem+json"), std::string::npos) << r.head;
  const json body = json::parse(r.body, nullptr, false);
  EXPECT_EQ(body.value("limit_bytes", 0), 4 << 20) << r.body;
  // A negative chunk size (CVE-2026-45352) never reaches 0.11.4's chunk parser.
  const RawResponse chunked = raw_exchange(server_->port(),
                                           "POST /v1/optimize HTTP/1.1\r\nHost: x\r\nContent-Type: "
                                           "application/x-ply\r\nTransfer-Encoding: chunked\r\n\r\n"
                                           "-2\r\nxx\r\n0\r\n\r\n");
  EXPECT_EQ(chunked.status, 411) << chunked.head;
  EXPECT_EQ(server_->client().Get("/healthz")->status, 200);
}

// Draco bomb (header claims 715M faces, as google/draco#1169): the sandboxed decode's memory cap
// turns it into 413 within seconds, and the service keeps serving.
TEST_F(ServerApi, DecoderBombIsContained) {
  if (!io::sandbox_caps_memory()) GTEST_SKIP() << "RLIMIT_AS is not applied under AddressSanitizer or ThreadSanitizer";
  const auto tet = io::write_mesh(icosphere(1.0, 0), io::MeshFormat::Draco);
  const auto varint = [](std::vector<std::uint8_t>& out, std::uint64_t v) {
    do {
      out.push_back(static_cast<std::uint8_t>((v & 0x7f) | (v > 0x7f ? 0x80 : 0)));
      v >>= 7;
    } while (v);
  };
  std::size_t at = 12;  // after "DRACO", version, type, method, flags, traversal
  const auto skip = [&] {
    while (tet.at(at) & 0x80) ++at;
    ++at;
  };
  skip();
  skip();
  const std::uint8_t attribute_data = tet.at(at++);
  skip();
  skip();
  std::vector<std::uint8_t> bomb(tet.begin(), tet.begin() + 12);
  varint(bomb, 1'000'000);
  varint(bomb, 715'827'882);
  bomb.push_back(attribute_data);
  varint(bomb, 715'827'882);
  varint(bomb, 0);
  bomb.insert(bomb.end(), tet.begin() + static_cast<std::ptrdiff_t>(at), tet.end());
  const auto start = std::chrono::steady_clock::now();
  const auto res = post("/v1/optimize", as_string(bomb), "application/x-draco");
  expect_problem(res, 413, "/v1/optimize", "POST");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 10.0);
  EXPECT_EQ(server_->client().Get("/healthz")->status, 200);
}

// Masks and Marching Cubes meshes take the slice-aware reconstruction unless pipeline=cascade; the
// path is in the provenance.
TEST_F(ServerApi, PipelineIsSelectableAndReported) {
  const std::string nii = nifti_bytes(sphere_mask(8.0));
  const auto standard = post("/v1/optimize", nii, "application/x-nifti");
  ASSERT_EQ(standard->status, 200);
  EXPECT_EQ(standard->get_header_value("X-Medmesh-Pipeline"), "slice-aware");
  EXPECT_EQ(standard->get_header_value("X-Medmesh-Slice-Prior"), "false");  // the tiny model has none
  const auto cascade = post("/v1/optimize?pipeline=cascade", nii, "application/x-nifti");
  ASSERT_EQ(cascade->status, 200);
  EXPECT_EQ(cascade->get_header_value("X-Medmesh-Pipeline"), "cascade");
  EXPECT_EQ(cascade->get_header_value("X-Medmesh-Slice-Prior"), "false");
  EXPECT_NE(standard->body, cascade->body);
  // A mesh that is not Marching Cubes of a mask runs the cascade and says why.
  const std::string ply = as_string(io::write_mesh(icosphere(5.0, 3), io::MeshFormat::Ply));
  for (const std::string query : {"", "?pipeline=slice-aware"}) {
    const auto mesh = post("/v1/optimize" + query, ply, "application/x-ply");
    ASSERT_EQ(mesh->status, 200) << query;
    EXPECT_EQ(mesh->get_header_value("X-Medmesh-Pipeline"), "cascade");
    EXPECT_EQ(mesh->get_header_value("X-Medmesh-Mesh-Grid").rfind("not recovered: ", 0), 0u);
  }
  // The MC mesh of the same mask gets its grid back and the mask's path, nearly to the same surface.
  const std::string mc = as_string(io::write_mesh(volume::marching_cubes(sphere_mask(8.0)), io::MeshFormat::Ply));
  const auto recovered = post("/v1/optimize?format=ply", mc, "application/x-ply");
  ASSERT_EQ(recovered->status, 200);
  EXPECT_EQ(recovered->get_header_value("X-Medmesh-Pipeline"), "slice-aware");
  EXPECT_EQ(recovered->get_header_value("X-Medmesh-Mesh-Grid"), "recovered");
  EXPECT_NEAR(std::stod(recovered->get_header_value("X-Medmesh-Volume-After")),
              std::stod(standard->get_header_value("X-Medmesh-Volume-After")),
              1e-3 * std::stod(standard->get_header_value("X-Medmesh-Volume-After")));
  const auto as_cascade = post("/v1/optimize?pipeline=cascade", mc, "application/x-ply");
  EXPECT_EQ(as_cascade->get_header_value("X-Medmesh-Pipeline"), "cascade");
  EXPECT_FALSE(as_cascade->has_header("X-Medmesh-Mesh-Grid"));
  expect_problem(post("/v1/optimize?pipeline=best", nii, "application/x-nifti"), 400, "/v1/optimize", "POST");
}

// Reliability finding 8: lengths that are not one decimal number are refused before the body
// (two different values were accepted, first wins: request smuggling behind a proxy taking the last).
TEST_F(ServerApi, ContentLengthMustBeOneDecimalNumber) {
  const std::string head = "POST /v1/optimize HTTP/1.1\r\nHost: x\r\nContent-Type: application/x-ply\r\n";
  for (const std::string lengths :
       {"Content-Length: 3\r\nContent-Length: 5\r\n", "Content-Length: -1\r\n", "Content-Length: abc\r\n",
        "Content-Length: 99999999999999999999999\r\n", "Content-Length: +3\r\n"}) {
    const RawResponse r = raw_exchange(server_->port(), head + lengths + "Connection: close\r\n\r\nply");
    EXPECT_EQ(r.status, 400) << lengths << r.head;
    EXPECT_NE(r.body.find("Content-Length"), std::string::npos) << r.body;
  }
  EXPECT_EQ(server_->client().Get("/healthz")->status, 200);
}

// Reliability findings 1 and 2: a 1.2 KB ASCII NRRD with a 1000-byte token aborted the whole
// service (teem's stack buffer); a header with CR-only line ends named a local file to mesh.
// Both are refused with a problem naming the field, and the service answers the next request.
TEST_F(ServerApi, HostileNrrdHeadersAreRefusedAndTheServiceStaysUp) {
  const std::string fields = "type: unsigned char\rdimension: 3\rsizes: 4 4 4\r";
  const auto ascii = post("/v1/optimize",
                          "NRRD0004\n" + std::string("type: uchar\ndimension: 3\nsizes: 4 4 4\n") +
                              "encoding: ascii\n\n" + std::string(1000, '7') + "\n",
                          "application/x-nrrd");
  expect_problem(ascii, 415, "/v1/optimize", "POST");
  EXPECT_NE(ascii->body.find("encoding"), std::string::npos) << ascii->body;
  const auto file = post("/v1/optimize?labels=all",
                         "NRRD0004\r" + fields + "data file: /etc/hostname\rencoding: raw\r\r", "application/x-nrrd");
  expect_problem(file, 415, "/v1/optimize", "POST");
  EXPECT_NE(file->body.find("detached"), std::string::npos) << file->body;
  EXPECT_EQ(file->body.find("/etc/hostname"), std::string::npos) << "the problem must not echo the path";
  EXPECT_EQ(server_->client().Get("/healthz")->status, 200);
  EXPECT_EQ(post("/v1/optimize", nifti_bytes(sphere_mask(8.0)), "application/x-nifti")->status, 200);
}

TEST_F(ServerApi, OperationsEndpoints) {
  auto c = server_->client();
  const auto health = c.Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  contract_->check("GET", "/healthz", health);
  const auto ready = c.Get("/readyz");
  EXPECT_EQ(ready->status, 200);
  contract_->check("GET", "/readyz", ready);
  const auto models = c.Get("/v1/models");
  ASSERT_EQ(models->status, 200);
  contract_->check("GET", "/v1/models", models);
  const json m = json::parse(models->body);
  EXPECT_EQ(m["default"], "tiny");
  ASSERT_EQ(m["models"].size(), 1u);
  EXPECT_EQ(m["models"][0]["checksum"].get<std::string>().rfind("sha256:", 0), 0u);
  EXPECT_EQ(m["models"][0]["stages"], 1);
  EXPECT_TRUE(m["models"][0]["slice_prior"].is_null());
  const auto spec = c.Get("/openapi.yaml");
  ASSERT_EQ(spec->status, 200);
  EXPECT_EQ(spec->body, read_text(std::filesystem::path(MEDMESH_SOURCE_DIR) / "proto/openapi.yaml"));
  // One optimisation, then its traces in the metrics.
  ASSERT_EQ(
      post("/v1/optimize", as_string(io::write_mesh(staircase_sphere(5.0), io::MeshFormat::Ply)), "application/x-ply")
          ->status,
      200);
  const auto metrics = c.Get("/metrics");
  ASSERT_EQ(metrics->status, 200);
  contract_->check("GET", "/metrics", metrics);
  EXPECT_EQ(metrics->get_header_value("Content-Type").rfind("text/plain; version=0.0.4", 0), 0u);
  for (const std::string series :
       {"medmesh_requests_total{route=\"/v1/optimize\",method=\"POST\",code=\"200\"}",
        "medmesh_request_duration_seconds_bucket{route=\"/v1/optimize\",le=\"+Inf\"}", "medmesh_queue_depth 0",
        "medmesh_workers_busy", "medmesh_request_bytes_total{route=\"/v1/optimize\"}",
        "medmesh_stage_duration_seconds_count{stage=\"cascade\"}", "medmesh_models_loaded 1", "medmesh_workers 2"})
    EXPECT_NE(metrics->body.find(series), std::string::npos) << series;
  // The memory gauges carry this process's numbers: a loaded model and a finished job leave more
  // than a megabyte resident and a heap of more than 100 kB.
  const auto gauge = [&](const std::string& name) {
    const std::size_t at = metrics->body.find("\n" + name + " ");
    return at == std::string::npos ? -1.0 : std::stod(metrics->body.substr(at + name.size() + 2));
  };
  EXPECT_GT(gauge("process_resident_memory_bytes"), 1e6);
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  EXPECT_GE(gauge("medmesh_heap_in_use_bytes"), 0.0);  // the sanitizer's allocator bypasses glibc's arenas
#else
  EXPECT_GT(gauge("medmesh_heap_in_use_bytes"), 1e5);
#endif
}

TEST_F(ServerApi, RequestIdsCorsAndPeerAddress) {
  auto c = server_->client();
  const auto mine = c.Get("/healthz", {{"X-Request-Id", "pacs-job.42"}, {"REMOTE_ADDR", "10.9.9.9"}});
  EXPECT_EQ(mine->get_header_value("X-Request-Id"), "pacs-job.42");
  const auto bad = c.Get("/healthz", {{"X-Request-Id", "no spaces allowed"}});
  EXPECT_EQ(bad->get_header_value("X-Request-Id").size(), 32u);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // async log
  const std::string log = server_->log();
  const auto line = log.find("\"request_id\":\"pacs-job.42\"");
  ASSERT_NE(line, std::string::npos);
  const std::string record = log.substr(log.rfind('\n', line) + 1, log.find('\n', line) - log.rfind('\n', line) - 1);
  EXPECT_NE(record.find("\"remote\":\"127.0.0.1\""), std::string::npos) << record;  // not the spoofed header

  const auto cors = c.Get("/v1/models", {{"Origin", "http://viewer.example"}});
  EXPECT_EQ(cors->get_header_value("Access-Control-Allow-Origin"), "http://viewer.example");
  EXPECT_NE(cors->get_header_value("Access-Control-Expose-Headers").find("X-Medmesh-Faces"), std::string::npos);
  const auto foreign = c.Get("/v1/models", {{"Origin", "http://evil.example"}});
  EXPECT_FALSE(foreign->has_header("Access-Control-Allow-Origin"));
  const auto preflight =
      c.Options("/v1/optimize", {{"Origin", "http://viewer.example"}, {"Access-Control-Request-Method", "POST"}});
  EXPECT_EQ(preflight->status, 204);
  EXPECT_EQ(preflight->get_header_value("Access-Control-Allow-Methods"), "POST");
}

TEST(ServerStart, TokenIsRequiredOnV1) {
  const auto dir = temp_dir() / "token-models";
  write_tiny_model(dir);
  Medmeshd server({"--models", dir.string(), "--token", "s3cret", "--workers", "1"});
  auto c = server.client();
  const auto denied = c.Get("/v1/models");
  ASSERT_TRUE(denied);
  EXPECT_EQ(denied->status, 401);
  EXPECT_EQ(denied->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(denied->get_header_value("WWW-Authenticate"), "Bearer");
  Contract().check("GET", "/v1/models", denied);
  EXPECT_EQ(c.Get("/v1/models", {{"Authorization", "Bearer wrong"}})->status, 401);
  EXPECT_EQ(c.Get("/v1/models", {{"Authorization", "Bearer s3cret"}})->status, 200);
  EXPECT_EQ(c.Get("/healthz")->status, 200);  // probes carry no token
  // Without the token the API's shape stays hidden: no 404/405 tells which routes and methods exist.
  EXPECT_EQ(c.Put("/v1/models", "x", "text/plain")->status, 401);
  EXPECT_EQ(c.Get("/v1/no-such-thing")->status, 401);
  EXPECT_EQ(c.Put("/v1/models", {{"Authorization", "Bearer s3cret"}}, "x", "text/plain")->status, 405);
}

// medmeshd re-executes itself once with glibc's huge-page malloc tunable (core/medmesh/huge_pages.hpp);
// MEDMESH_HUGE_PAGES=0 keeps the environment as it was.
std::string environment_of(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/environ", std::ios::binary);
  std::string env((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::replace(env.begin(), env.end(), '\0', '\n');
  return env;
}

TEST(ServerStart, RunsOnHugePageMallocUnlessTurnedOff) {
  Medmeshd with({});
  EXPECT_NE(environment_of(with.pid()).find("GLIBC_TUNABLES=glibc.malloc.hugetlb=1\n"), std::string::npos);
  EXPECT_EQ(with.client().Get("/healthz")->status, 200);
  Medmeshd without({}, true, LaunchFaults{.environment = {"MEDMESH_HUGE_PAGES=0"}, .max_file_bytes = std::nullopt});
  EXPECT_EQ(environment_of(without.pid()).find("glibc.malloc.hugetlb"), std::string::npos);
  EXPECT_EQ(without.client().Get("/healthz")->status, 200);
}

TEST(ServerStart, FailsFastWithoutAValidModel) {
  const auto dir = temp_dir() / "no-models";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "broken.mmodel.json") << "{\"format_version\": 1}";
  Medmeshd server({"--models", dir.string()}, /*wait_ready=*/false);
  EXPECT_EQ(server.wait_exit(30), 3);
  const std::string log = server.log();
  EXPECT_NE(log.find("no valid model"), std::string::npos) << log;
  EXPECT_NE(log.find("broken.mmodel.json"), std::string::npos) << log;
}

TEST(ServerStart, RefusesMoreComputeThreadsThanCores) {
  const auto dir = temp_dir() / "cores-models";
  write_tiny_model(dir);
  Medmeshd server({"--models", dir.string(), "--cores", "2", "--workers", "2", "--threads-per-job", "2"}, false);
  EXPECT_EQ(server.wait_exit(30), 2);
  EXPECT_NE(server.log().find("exceed the 2 cores"), std::string::npos) << server.log();
}

}  // namespace
}  // namespace medmesh::test
