// Reliability must-show: a corpus of over 500 malformed requests across every input type (PLY binary
// and ASCII, OBJ, STL, OFF, Draco, NIfTI, NIfTI.gz, NRRD, DICOM SEG): truncations, junk after the
// data, broken magic and counts, wrong declared types, garbage and empty bodies, absurd query
// parameters, bombs. Every one is answered by a 4xx application/problem+json with a detail; the
// service stays up, the next valid request gives the same bytes as before the corpus, and (where
// the build has no sanitizer that keeps freed memory) its RSS is back within 10 %.
#include <random>

#include "dicom_seg_fixture.hpp"
#include "medmesh/sandbox.hpp"
#include "server_support.hpp"

namespace medmesh::test {
namespace {

struct Input {
  std::string name, content_type, bytes;
  bool volume = false;
  bool counts_its_data = true;  // truncation anywhere is malformed (binary data, declared counts)
};

struct Case {
  std::string name, query, content_type, body;
};

std::string nrrd_of(const MaskVolume& v) {
  std::string out =
      "NRRD0004\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\nsizes: " + std::to_string(v.dims[0]) + " " +
      std::to_string(v.dims[1]) + " " + std::to_string(v.dims[2]) +
      "\nspace directions: (1,0,0) (0,1,0) (0,0,2.5)\nspace origin: (0,0,0)\nencoding: raw\n\n";
  for (const auto label : v.labels) out.push_back(static_cast<char>(label));
  return out;
}

std::vector<Input> valid_inputs() {
  const Mesh sphere = icosphere(5.0, 2);
  io::MeshWriteOptions ascii;
  ascii.binary = false;
  SegFixture seg;
  const Vec3 centre = seg.world(41, 23, 6);
  seg.add_segment(1, 0, 12,
                  [&](int i, int j, int k) -> std::uint8_t { return (seg.world(i, j, k) - centre).norm() <= 9; });
  const MaskVolume mask = sphere_mask(6.0);
  return {
      {"ply", "application/x-ply", as_string(io::write_mesh(sphere, io::MeshFormat::Ply)), false, true},
      {"ply-ascii", "application/x-ply", as_string(io::write_mesh(sphere, io::MeshFormat::Ply, ascii)), false, true},
      {"obj", "model/obj", as_string(io::write_mesh(sphere, io::MeshFormat::Obj)), false, false},
      {"stl", "model/stl", as_string(io::write_mesh(sphere, io::MeshFormat::Stl)), false, true},
      {"off", "application/octet-stream", as_string(io::write_mesh(sphere, io::MeshFormat::Off)), false, true},
      {"drc", "application/x-draco", as_string(io::write_mesh(sphere, io::MeshFormat::Draco)), false, true},
      {"nii", "application/x-nifti", nifti_bytes(mask, "corpus.nii"), true, true},
      {"nii.gz", "application/gzip", nifti_bytes(mask, "corpus.nii.gz"), true, true},
      {"nrrd", "application/x-nrrd", nrrd_of(mask), true, true},
      {"seg", "application/dicom", write_seg(seg), true, true},
  };
}

std::vector<Case> malformed_corpus(const std::vector<Input>& inputs) {
  std::vector<Case> cases;
  std::mt19937 rng(20261222);
  for (const Input& in : inputs) {
    const std::string& b = in.bytes;
    // Cut at 2.5 %, 5 %, ..., 97.5 %: short of the declared data (or, for text, of its counts).
    if (in.counts_its_data)
      for (int i = 1; i < 40; ++i)
        cases.push_back({in.name + " cut at " + std::to_string(i * 25) + "/1000", "", in.content_type,
                         b.substr(0, b.size() * std::size_t(i) / 40)});
    for (const std::string& junk : {std::string("\x01\x02\x03", 3), std::string("JUNK"), std::string(100, '\xff')})
      cases.push_back(
          {in.name + " with " + std::to_string(junk.size()) + " junk bytes after it", "", in.content_type, b + junk});
    // Broken magic (binary STL has none: its 80-byte header is free text, so break its count).
    if (in.name == "stl") {
      std::string lying = b;
      lying.replace(80, 4, "\xff\xff\xff\x7f");
      cases.push_back({"stl claiming 2^31 triangles", "", in.content_type, lying});
    } else {
      for (const std::string& magic : {std::string("ABCD"), std::string(4, '\0')}) {
        std::string broken = b;
        broken.replace(in.name == "seg" ? 128 : 0, 4, magic);
        cases.push_back({in.name + " with its magic overwritten", "", in.content_type, broken});
      }
    }
    // Declared as something the bytes are not.
    for (const char* type : {"application/x-draco", "application/x-nifti", "application/dicom", "image/png",
                             "text/plain", "application/x-www-form-urlencoded"})
      if (type != in.content_type && !(in.name == "nii.gz" && std::string(type) == "application/x-nifti"))
        cases.push_back({in.name + " declared as " + type, "", type, b});
    cases.push_back({in.name + " empty", "", in.content_type, ""});
    if (!in.volume) cases.push_back({in.name + " with a label (masks only)", "label=1", in.content_type, b});
  }
  // Absurd or unknown parameters, on a mesh and on a mask.
  const std::vector<std::string> queries{"stages=-1",
                                         "stages=99",
                                         "stages=1.5",
                                         "quantization=0",
                                         "quantization=31",
                                         "quantization=x",
                                         "decimate=2",
                                         "decimate=-0.5",
                                         "decimate=nan",
                                         "decimate_error=-1",
                                         "decimate_error=inf",
                                         "slice_direction=0,0,0",
                                         "slice_direction=1,nan,0",
                                         "slice_direction=up",
                                         "frame=xyz",
                                         "format=gif",
                                         "pipeline=fast",
                                         "model=absent",
                                         "colour=red",
                                         "stages=1&stages=0",
                                         "labels=some",
                                         "label=0",
                                         "label=abc",
                                         "label=1&labels=all",
                                         "quantization=1e9"};
  for (const std::size_t which : {std::size_t(0), std::size_t(6)})
    for (const std::string& q : queries)
      cases.push_back({inputs[which].name + " ?" + q, q, inputs[which].content_type, inputs[which].bytes});
  // Garbage of every size class, sniffed.
  for (int i = 0; i < 20; ++i) {
    std::string garbage(std::size_t(1) << (i % 13), '\0');
    for (auto& c : garbage) c = static_cast<char>(rng() % 256);
    cases.push_back({"garbage " + std::to_string(i), "", "application/octet-stream", garbage});
  }
  // Bombs: a NIfTI header claiming 2000^3 voxels, a small gzip of a grid past the voxel limit (a
  // body past the byte limit is sent by hand, below).
  std::string nii = inputs[6].bytes;
  const std::int16_t huge[3] = {2000, 2000, 2000};
  std::memcpy(nii.data() + 42, huge, sizeof huge);
  cases.push_back({"nifti header claiming 2000^3 voxels", "", "application/x-nifti", nii});
  MaskVolume big = sphere_mask(6.0, 1, Vec3(20, 20, 20), 40);
  big.dims = {256, 256, 64};
  big.labels.assign(big.num_voxels(), 0);
  big.labels[0] = 1;
  cases.push_back({"gzip nifti past the voxel limit", "", "application/gzip", nifti_bytes(big, "big.nii.gz")});
  return cases;
}

long rss_kb(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return 0;
}

TEST(ServerMalformedCorpus, EveryRequestIsA4xxProblemAndTheServiceStaysWhole) {
  Medmeshd server({"--models", tiny_models_dir().string(), "--workers", "1", "--max-body-mb", "4", "--max-voxels",
                   "2000000", "--queue", "8"});
  auto client = server.client(60);
  const std::vector<Input> inputs = valid_inputs();
  // Warm-up: every valid input once (each must be accepted), then the answer to compare with.
  for (const Input& in : inputs) {
    const auto ok = client.Post("/v1/optimize?pipeline=cascade", in.bytes, in.content_type.c_str());
    ASSERT_TRUE(ok) << in.name;
    ASSERT_EQ(ok->status, 200) << in.name << ": " << ok->body;
  }
  const auto before = client.Post("/v1/optimize?format=ply", inputs[0].bytes, "application/x-ply");
  ASSERT_EQ(before->status, 200);
  const long rss_before = rss_kb(server.pid());

  const std::vector<Case> cases = malformed_corpus(inputs);
  EXPECT_GE(cases.size() + 1, 500u);
  std::vector<std::string> wrong;
  std::map<int, int> statuses;
  for (const Case& c : cases) {
    const std::string target = "/v1/optimize" + (c.query.empty() ? "" : "?" + c.query);
    const auto r = client.Post(target, c.body, c.content_type.c_str());
    if (!r) {
      wrong.push_back(c.name + ": no response (" + httplib::to_string(r.error()) + ")");
      ASSERT_TRUE(server.running()) << "the service died on " << c.name;
      continue;
    }
    ++statuses[r->status];
    const json body = json::parse(r->body, nullptr, false);
    const bool problem = r->status >= 400 && r->status < 500 &&
                         r->get_header_value("Content-Type") == "application/problem+json" && body.is_object() &&
                         body.value("status", 0) == r->status && !body.value("detail", "").empty();
    if (!problem) wrong.push_back(c.name + ": " + std::to_string(r->status) + " " + r->body.substr(0, 200));
  }
  // A body past --max-body-mb is refused from its Content-Length, before a byte of it is read (a
  // client library that keeps writing sees its connection closed, so this one is sent by hand).
  const RawResponse too_long = raw_exchange(
      server.port(), "POST /v1/optimize HTTP/1.1\r\nHost: x\r\nContent-Type: application/x-ply\r\nContent-Length: " +
                         std::to_string(5u << 20) + "\r\n\r\n");
  ++statuses[too_long.status];
  if (too_long.status != 413 || too_long.head.find("application/problem+json") == std::string::npos)
    wrong.push_back("body past the byte limit: " + too_long.head);
  std::string listed;
  for (std::size_t i = 0; i < wrong.size() && i < 20; ++i) listed += "\n  " + wrong[i];
  EXPECT_TRUE(wrong.empty()) << wrong.size() << " of " << cases.size() + 1
                             << " not answered by a 4xx problem:" << listed;
  std::string spread;
  for (const auto& [status, n] : statuses) spread += " " + std::to_string(status) + ": " + std::to_string(n);
  RecordProperty("statuses", spread);

  ASSERT_TRUE(server.running());
  const auto after = client.Post("/v1/optimize?format=ply", inputs[0].bytes, "application/x-ply");
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, 200);
  EXPECT_EQ(after->body, before->body);
  // AddressSanitizer keeps freed memory in quarantine, so RSS says nothing there.
  if (sandbox_caps_memory()) {
    const long rss_after = rss_kb(server.pid());
    RecordProperty("rss_kb", std::to_string(rss_before) + " -> " + std::to_string(rss_after));
    EXPECT_LE(rss_after, rss_before * 11 / 10) << "RSS " << rss_before << " kB before the corpus";
  }
}

}  // namespace
}  // namespace medmesh::test
