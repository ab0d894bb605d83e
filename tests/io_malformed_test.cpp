// A corpus of malformed inputs (truncated, garbage, empty, lying headers for every format): each
// gives a medmesh::Error of a sensible kind, in-process and sandboxed, never a crash. The corpus
// is generated here (tests/fixtures/malformed/README.md); MEDMESH_DUMP_MALFORMED=dir writes it out
// as a fuzzing seed corpus.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "medmesh/error.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "test_support.hpp"

namespace medmesh::io {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes text(std::string_view s) { return Bytes(s.begin(), s.end()); }
Bytes truncate(Bytes b, double fraction) {
  b.resize(static_cast<std::size_t>(static_cast<double>(b.size()) * fraction));
  return b;
}
void put_u32(Bytes& b, std::size_t at, std::uint32_t v) { std::memcpy(b.data() + at, &v, 4); }

struct Malformed {
  std::string name;
  Bytes bytes;
  std::optional<MeshFormat> format;  // nullopt: sniffed
  std::optional<ErrorKind> kind;     // nullopt: any Error
  bool may_decode = false;           // hostile but decodable: then the result must be sane
};

std::vector<Malformed> corpus() {
  const Mesh tet = test::icosphere(1.0, 0);
  const Bytes ply_bin = write_mesh(tet, MeshFormat::Ply);
  MeshWriteOptions ascii;
  ascii.binary = false;
  const Bytes ply_txt = write_mesh(tet, MeshFormat::Ply, ascii);
  const Bytes stl_bin = write_mesh(tet, MeshFormat::Stl);
  const Bytes stl_txt = write_mesh(tet, MeshFormat::Stl, ascii);
  const Bytes obj = write_mesh(tet, MeshFormat::Obj);
  const Bytes off = write_mesh(tet, MeshFormat::Off);
  const Bytes drc = write_mesh(tet, MeshFormat::Draco);
  Bytes garbage(512);
  for (std::size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<std::uint8_t>((i * 7919 + 13) % 251);

  std::vector<Malformed> c;
  c.push_back({"empty", {}, std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"empty_as_ply", {}, MeshFormat::Ply, ErrorKind::InvalidInput});
  c.push_back({"garbage_sniffed", garbage, std::nullopt, ErrorKind::UnsupportedFormat});
  for (MeshFormat f : {MeshFormat::Ply, MeshFormat::Obj, MeshFormat::Stl, MeshFormat::Off, MeshFormat::Draco})
    c.push_back({std::string("garbage_as_") + to_string(f), garbage, f, std::nullopt});

  // Junk after a complete file (reliability finding 8).
  const auto with_junk = [](Bytes b) {
    b.insert(b.end(), {'j', 'u', 'n', 'k', '\n'});
    return b;
  };
  c.push_back({"ply_binary_trailing_junk", with_junk(ply_bin), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"ply_ascii_trailing_junk", with_junk(ply_txt), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"stl_binary_trailing_junk", with_junk(stl_bin), MeshFormat::Stl, ErrorKind::InvalidInput});
  c.push_back({"stl_ascii_trailing_junk", with_junk(stl_txt), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"draco_trailing_junk", with_junk(drc), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"obj_trailing_junk", with_junk(obj), MeshFormat::Obj, ErrorKind::InvalidInput});
  c.push_back({"off_trailing_junk", with_junk(off), MeshFormat::Off, ErrorKind::InvalidInput});

  // PLY
  c.push_back({"ply_binary_truncated", truncate(ply_bin, 0.8), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"ply_ascii_truncated", truncate(ply_txt, 0.6), std::nullopt, std::nullopt});
  c.push_back(
      {"ply_header_only", text("ply\nformat binary_little_endian 1.0\n"), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"ply_billion_faces",
               text("ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                    "property float y\nproperty float z\nelement face 1000000000\n"
                    "property list uchar int vertex_indices\nend_header\n"),
               std::nullopt, ErrorKind::TooLarge});
  c.push_back({"ply_lying_counts_under_limits",
               text("ply\nformat binary_little_endian 1.0\nelement vertex 1000000\nproperty float x\n"
                    "property float y\nproperty float z\nelement face 2000000\n"
                    "property list uchar int vertex_indices\nend_header\n\x01\x02\x03"),
               std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"ply_4e9_vertices",
               text("ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty double x\nend_header\n"), std::nullopt,
               ErrorKind::TooLarge});
  c.push_back({"ply_negative_count", text("ply\nformat ascii 1.0\nelement vertex -5\nproperty float x\nend_header\n"),
               std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"ply_bad_type", text("ply\nformat ascii 1.0\nelement vertex 1\nproperty quaternion x\nend_header\n0\n"),
               std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"ply_no_faces",
               text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n"),
               std::nullopt, ErrorKind::Unusable});
  c.push_back({"ply_face_index_out_of_range",
               text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                    "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"),
               std::nullopt, std::nullopt});

  // Reliability finding 6: non-finite ASCII values sent OpenMesh's reader on with stale counts.
  for (const char* value : {"nan", "inf", "-inf", "1e999"})
    c.push_back({std::string("ply_ascii_") + (value[0] == '-'   ? "minus_inf"
                                              : value[0] == '1' ? "overflow"
                                                                : value),
                 text(std::string("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                  "end_header\n") +
                      value + " 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
                 std::nullopt, ErrorKind::InvalidInput});
  c.push_back(
      {"obj_nan_vertex", text("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"obj_short_vertex", text("v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"ply_ascii_huge_list_count",
               text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "property float z\nelement face 1\nproperty list uint int vertex_indices\n"
                    "end_header\n0 0 0\n1 0 0\n0 1 0\n4000000000 0 1 2\n"),
               std::nullopt, ErrorKind::InvalidInput});
  Bytes ply_bad_index = ply_bin;
  put_u32(ply_bad_index, ply_bin.size() - 4, 1000);  // last index of the last face
  c.push_back({"ply_binary_index_out_of_range", ply_bad_index, std::nullopt, ErrorKind::InvalidInput});
  // Found by tests/fuzz: OpenMesh's PLY header parser loops forever on an unparsable version.
  c.push_back({"ply_bad_version",
               text("ply\nformat binary_little_endian \xca"
                    "1.om\nelement vertex 0\nend_header\n"),
               std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"ply_unknown_element",
               text("ply\nformat ascii 1.0\nelement material 1\nproperty float x\nend_header\n0\n"), std::nullopt,
               ErrorKind::UnsupportedFormat});

  // STL
  c.push_back({"stl_binary_truncated", truncate(stl_bin, 0.9), MeshFormat::Stl, ErrorKind::InvalidInput});
  Bytes stl_lying = stl_bin;
  put_u32(stl_lying, 80, 1u << 30);
  c.push_back({"stl_binary_lying_count", stl_lying, MeshFormat::Stl, ErrorKind::InvalidInput});
  Bytes stl_zero(84, 0);
  c.push_back({"stl_binary_zero_triangles", stl_zero, MeshFormat::Stl, ErrorKind::Unusable});
  c.push_back({"stl_short", text("xyz"), MeshFormat::Stl, ErrorKind::InvalidInput});
  c.push_back({"stl_ascii_truncated", truncate(stl_txt, 0.5), std::nullopt, std::nullopt});
  c.push_back({"stl_ascii_no_facets", text("solid empty\nendsolid empty\n"), std::nullopt, ErrorKind::Unusable});
  c.push_back({"stl_ascii_nan",
               text("solid n\nfacet normal 0 0 1\nouter loop\nvertex nan 0 0\n"
                    "vertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid n\n"),
               std::nullopt, std::nullopt, true});

  // OBJ
  c.push_back(
      {"obj_index_out_of_range", text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"obj_index_zero", text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"), std::nullopt, ErrorKind::InvalidInput});
  c.push_back(
      {"obj_negative_too_far", text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n"), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"obj_texcoord_missing", text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/2 3/3\n"), std::nullopt,
               ErrorKind::InvalidInput});
  c.push_back({"obj_no_faces", text("v 0 0 0\nv 1 0 0\n"), std::nullopt, ErrorKind::Unusable});
  c.push_back({"obj_two_vertex_face", text("v 0 0 0\nv 1 0 0\nf 1 2\n"), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"obj_mtllib_dev_zero", text("mtllib /dev/zero\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), std::nullopt,
               std::nullopt, true});
  c.push_back({"obj_truncated", truncate(obj, 0.7), MeshFormat::Obj, std::nullopt});

  // OFF
  c.push_back({"off_truncated", truncate(off, 0.5), MeshFormat::Off, std::nullopt});
  c.push_back({"off_lying_counts", text("OFF\n100000 200000 0\n0 0 0\n"), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"off_huge_counts", text("OFF\n4000000000 1 0\n"), std::nullopt, ErrorKind::TooLarge});
  c.push_back({"off_binary", text("OFF BINARY\n3 1 0\n\x01\x02\x03\x04"), std::nullopt, ErrorKind::UnsupportedFormat});
  // Found by tests/fuzz: OpenMesh loops for as many indices as a face claims on a failed stream.
  c.push_back({"off_face_count_loop", text("OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n40 10 3\n-2 1\n30\n"), std::nullopt,
               ErrorKind::InvalidInput});
  c.push_back({"off_color_variant", text("COFF\n3 1 0\n0 0 0 1 1 1 1\n1 0 0 1 1 1 1\n0 1 0 1 1 1 1\n3 0 1 2\n"),
               std::nullopt, ErrorKind::UnsupportedFormat});
  c.push_back({"off_no_counts", text("OFF\n"), std::nullopt, ErrorKind::InvalidInput});
  c.push_back(
      {"off_bad_index", text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n"), std::nullopt, ErrorKind::InvalidInput});

  // Draco
  c.push_back({"drc_magic_only", text("DRACO"), std::nullopt, ErrorKind::InvalidInput});
  c.push_back({"drc_truncated", truncate(drc, 0.6), std::nullopt, std::nullopt});
  Bytes drc_flipped = drc;
  for (std::size_t i = 11; i < drc_flipped.size(); i += 3) drc_flipped[i] ^= 0x5a;
  c.push_back({"drc_corrupt_body", drc_flipped, std::nullopt, std::nullopt});
  Bytes drc_version = drc;
  drc_version[5] = 9;
  c.push_back({"drc_future_version", drc_version, std::nullopt, std::nullopt});
  // Found by tests/fuzz: a Draco position attribute stored as bool (UB when converted).
  static const char kDracoBoolPositions[] =
      "\x44\x52\x41\x43\x4f\x02\x02\x01\x01\x00\x00\x00\x04\x04\x00\x03"
      "\x00\x00\x01\x2f\x01\x01\x10\x01\xff\x00\x00\x01\x00\x0b\x03\x00"
      "\x15\x00\x00\x00\x44\x52\x41\x43\x4f\x02\x02\x01\x01\x00\x00\x00"
      "\x04\xff\xff\xff\xbe\xff\xff\x10\x01\xff\x44\x52\x41\x65\x6e\x6f"
      "\x65\x6e\x64\x20\x31\x0a\x20\x30\x30\x20\x33\x20\x4f\x34\x0a\x33"
      "\x20\x31";
  c.push_back({"drc_bool_positions", Bytes(kDracoBoolPositions, kDracoBoolPositions + sizeof kDracoBoolPositions - 1),
               std::nullopt, std::nullopt});
  // Found by tests/fuzz (read_mesh_fuzzer, 4.5 M runs): a bitstream-1.1 header whose raw 32-bit
  // counts made Draco reserve 11.5 GB for its corner table; legacy bitstreams are refused.
  static const char kDracoLegacyCounts[] =
      "DRACO\x01\x01\x01\x01\x01\x01\x01\x05OFF\n0 4294962527\x01\x01\x01\x01\x01\x01\x01\x01"
      "900000 0\n\x00vn";
  c.push_back({"drc_legacy_bitstream_counts",
               Bytes(kDracoLegacyCounts, kDracoLegacyCounts + sizeof kDracoLegacyCounts - 1), std::nullopt,
               ErrorKind::UnsupportedFormat});
  // A 2.2 edgebreaker header declaring 100 M faces (over the 60 M default): refused from the header.
  const Bytes drc_face_bomb = {'D',
                               'R',
                               'A',
                               'C',
                               'O',
                               2,
                               2,
                               1,
                               1,
                               0,
                               0,
                               /*traversal*/ 0,
                               /*vertices*/ 4,
                               /*faces 100 M*/ 0x80,
                               0xc2,
                               0xd7,
                               0x2f,
                               /*attribute data*/ 0,
                               /*symbols 100 M*/ 0x80,
                               0xc2,
                               0xd7,
                               0x2f,
                               /*split symbols*/ 0};
  c.push_back({"drc_declared_face_bomb", drc_face_bomb, std::nullopt, ErrorKind::TooLarge});
  return c;
}

void expect_error(const Malformed& m, bool sandboxed) {
  SCOPED_TRACE(m.name + (sandboxed ? " (sandboxed)" : " (in process)"));
  try {
    const Mesh mesh = read_mesh(m.bytes, m.format, {}, DecodeOptions{.sandboxed = sandboxed});
    if (!m.may_decode) {
      ADD_FAILURE() << "decoded " << mesh.num_faces() << " faces from malformed input";
    } else {
      EXPECT_TRUE(mesh.vertices.allFinite());
      EXPECT_GE(mesh.faces.minCoeff(), 0);
      EXPECT_LT(mesh.faces.maxCoeff(), static_cast<std::int32_t>(mesh.num_vertices()));
    }
  } catch (const Error& e) {
    EXPECT_FALSE(std::string(e.what()).empty());
    if (m.kind) {
      EXPECT_EQ(e.kind(), *m.kind) << e.what();
    }
  }
}

TEST(IoMalformed, EveryCaseGivesAnError) {
  const auto cases = corpus();
  for (const Malformed& m : cases) expect_error(m, false);
}

TEST(IoMalformed, EveryCaseGivesAnErrorSandboxed) {
  const auto cases = corpus();
  for (const Malformed& m : cases) expect_error(m, true);
}

// The header check reads past metadata: a labelled mesh (an attribute metadata entry) still decodes.
TEST(IoMalformed, DracoWithMetadataStillDecodes) {
  const Mesh tet = test::icosphere(1.0, 1);
  MeshWriteOptions labelled;
  labelled.vertex_labels.assign(tet.num_vertices(), 7);
  const Mesh back =
      read_mesh(write_mesh(tet, MeshFormat::Draco, labelled), std::nullopt, {}, DecodeOptions{.sandboxed = false});
  EXPECT_EQ(back.num_faces(), tet.num_faces());
  InputLimits few;
  few.max_faces = tet.num_faces() - 1;
  EXPECT_EQ(test::thrown_kind([&] {
              read_mesh(write_mesh(tet, MeshFormat::Draco, labelled), std::nullopt, few,
                        DecodeOptions{.sandboxed = false});
            }),
            ErrorKind::TooLarge);
}

TEST(IoMalformed, DumpCorpusWhenAsked) {
  const char* dir = std::getenv("MEDMESH_DUMP_MALFORMED");
  if (!dir) GTEST_SKIP() << "set MEDMESH_DUMP_MALFORMED=dir to write the corpus as fuzz seeds";
  std::filesystem::create_directories(dir);
  for (const Malformed& m : corpus()) {
    std::ofstream out(std::filesystem::path(dir) / m.name, std::ios::binary);
    out.write(reinterpret_cast<const char*>(m.bytes.data()), static_cast<std::streamsize>(m.bytes.size()));
  }
}

}  // namespace
}  // namespace medmesh::io
