// Round trips through every format (PLY/STL ascii+binary, OBJ, OFF, Draco) from memory and files,
// sniffing, writer sanitizing, and OpenMesh IO under concurrent callers.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <thread>

#include "medmesh/error.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/io/sandboxed_decode.hpp"
#include "test_support.hpp"

namespace medmesh::io {
namespace {

// Largest distance from a vertex of `a` to the nearest vertex of `b` (brute force: small meshes).
double max_nearest_distance(const Mesh& a, const Mesh& b) {
  double worst = 0.0;
  for (Eigen::Index i = 0; i < a.vertices.rows(); ++i)
    worst = std::max(worst, std::sqrt((b.vertices.rowwise() - a.vertices.row(i)).rowwise().squaredNorm().minCoeff()));
  return worst;
}

// A 300 mm object away from the origin, as patient coordinates are.
Mesh sphere300() { return test::icosphere(150.0, 2, Vec3(120.0, -80.0, 310.0)); }

struct Case {
  MeshFormat format;
  bool binary;
  double tolerance;  // mm
  bool keeps_order;  // vertex order survives the round trip
};

class IoRoundTrip : public ::testing::TestWithParam<Case> {};

TEST_P(IoRoundTrip, GeometryAndTopologySurvive) {
  const Case c = GetParam();
  const Mesh mesh = sphere300();
  MeshWriteOptions options;
  options.binary = c.binary;
  const std::vector<std::uint8_t> bytes = write_mesh(mesh, c.format, options);
  EXPECT_EQ(sniff_mesh_format(bytes), c.format);

  for (const auto& format : {std::optional<MeshFormat>(c.format), std::optional<MeshFormat>()}) {
    const Mesh back = read_mesh(bytes, format);
    ASSERT_EQ(back.num_faces(), mesh.num_faces());
    ASSERT_EQ(back.num_vertices(), mesh.num_vertices());
    EXPECT_LT(max_nearest_distance(mesh, back), c.tolerance);
    EXPECT_LT(max_nearest_distance(back, mesh), c.tolerance);
    // Relative change of volume and area: at most ~3x (2x) the positional error over the radius.
    const double rel = 3.0 * c.tolerance / 150.0;
    EXPECT_NEAR(signed_volume(back), signed_volume(mesh), rel * signed_volume(mesh));
    EXPECT_NEAR(surface_area(back), surface_area(mesh), rel * surface_area(mesh));
    if (c.keeps_order) {
      EXPECT_LT((back.vertices - mesh.vertices).cwiseAbs().maxCoeff(), c.tolerance);
      EXPECT_EQ(back.faces, mesh.faces);
    }
  }
  // The in-process decoder (fuzzing path) agrees with the sandboxed one.
  const Mesh a = read_mesh(bytes, c.format, {}, DecodeOptions{.sandboxed = false});
  const Mesh b = read_mesh(bytes, c.format, {}, DecodeOptions{.sandboxed = true});
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.faces, b.faces);
}

// float32 storage: ~3e-5 mm at 460 mm from the origin. Draco 16 bits: sqrt(3)/2 * 300/65535.
INSTANTIATE_TEST_SUITE_P(
    AllFormats, IoRoundTrip,
    ::testing::Values(Case{MeshFormat::Ply, true, 1e-4, true}, Case{MeshFormat::Ply, false, 1e-4, true},
                      Case{MeshFormat::Stl, true, 1e-4, false}, Case{MeshFormat::Stl, false, 1e-4, false},
                      Case{MeshFormat::Obj, false, 1e-4, true}, Case{MeshFormat::Off, false, 1e-4, true},
                      Case{MeshFormat::Draco, true, 0.01, false}),
    [](const auto& info) {
      return std::string(to_string(info.param.format)) + (info.param.binary ? "_binary" : "_ascii");
    });

// Coordinates on a 1/8 mm grid are exact in float32 and in ascii, so the binary STL reader can be
// compared bit for bit with OpenMesh's ascii STL reader: same welding, same vertex order.
TEST(IoStl, BinaryReaderWeldsLikeOpenMesh) {
  Mesh mesh = test::icosphere(40.0, 2, Vec3(100.0, -60.0, 250.0));
  mesh.vertices = (mesh.vertices * 8.0).array().round() / 8.0;
  MeshWriteOptions ascii;
  ascii.binary = false;
  const Mesh from_binary = read_mesh(write_mesh(mesh, MeshFormat::Stl), MeshFormat::Stl);
  const Mesh from_ascii = read_mesh(write_mesh(mesh, MeshFormat::Stl, ascii), MeshFormat::Stl);
  EXPECT_EQ(from_binary.num_vertices(), mesh.num_vertices());
  EXPECT_EQ(from_binary.vertices, from_ascii.vertices);
  EXPECT_EQ(from_binary.faces, from_ascii.faces);
}

// Hand-written records: -0 and +0 weld, a facet degenerate after welding is dropped, NaN is refused.
TEST(IoStl, BinaryReaderDropsDegenerateFacetsAndRefusesNaN) {
  const auto stl = [](const std::vector<std::array<float, 9>>& facets) {
    std::vector<std::uint8_t> b(84 + 50 * facets.size(), 0);
    const auto n = static_cast<std::uint32_t>(facets.size());
    std::memcpy(b.data() + 80, &n, 4);
    for (std::size_t f = 0; f < facets.size(); ++f) std::memcpy(b.data() + 84 + 50 * f + 12, facets[f].data(), 36);
    return b;
  };
  const Mesh m =
      read_mesh(stl({{0, 0, 0, 1, 0, 0, 0, 1, 0}, {-0.0f, 0, 0, 0, 1, 0, 0, 0, 1}, {1, 0, 0, 1, 0, 0, 5, 5, 5}}),
                MeshFormat::Stl);
  EXPECT_EQ(m.num_vertices(), 5);  // (0,0,0) once, (1,0,0), (0,1,0), (0,0,1), (5,5,5)
  ASSERT_EQ(m.num_faces(), 2);
  EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(test::thrown_kind([&] {
              read_mesh(stl({{0, 0, 0, 1, 0, 0, 0, std::nanf(""), 0}}), MeshFormat::Stl);
            }),
            ErrorKind::InvalidInput);
}

// A PLY of seven vertices in a double-precision layout with properties around x, y, z: a quad, a
// triangle naming a vertex twice, and a pentagon beside the quad. `face_extras` adds a scalar before
// and a list after each face's indices, a layout OpenMesh's reader misreads (it found no faces).
std::vector<std::uint8_t> ply_with_extras(bool ascii, bool big_endian, bool face_extras) {
  const std::array<std::array<double, 3>, 7> v{
      {{0, 0, 0}, {1.123456789012, 0, 0}, {1, 1, 0}, {0, 1, 1e-9}, {2, -0.5, 0}, {3, 0.5, 0}, {2, 1.5, -3.25}}};
  const std::vector<std::vector<std::int32_t>> f{{0, 1, 2, 3}, {1, 1, 2}, {1, 4, 5, 6, 2}};
  std::string head = std::string("ply\nformat ") +
                     (ascii        ? "ascii"
                      : big_endian ? "binary_big_endian"
                                   : "binary_little_endian") +
                     " 1.0\ncomment extras\nelement vertex 7\nproperty double x\nproperty float nx\n"
                     "property double y\nproperty uchar red\nproperty double z\nelement face 3\n" +
                     (face_extras ? "property uchar flags\n" : "") + "property list uchar int vertex_indices\n" +
                     (face_extras ? "property list uchar float texcoord\n" : "") + "end_header\n";
  std::vector<std::uint8_t> out(head.begin(), head.end());
  const auto put = [&](const auto value) {
    if (ascii) {
      std::ostringstream text;
      text.precision(17);
      text << +value << ' ';
      const std::string t = text.str();
      out.insert(out.end(), t.begin(), t.end());
      return;
    }
    std::array<std::uint8_t, sizeof value> b;
    std::memcpy(b.data(), &value, sizeof value);
    if (big_endian) std::reverse(b.begin(), b.end());
    out.insert(out.end(), b.begin(), b.end());
  };
  for (const auto& p : v) {
    put(p[0]), put(0.5f), put(p[1]), put(std::uint8_t{200}), put(p[2]);
    if (ascii) out.push_back('\n');
  }
  for (const auto& face : f) {
    if (face_extras) put(std::uint8_t{7});
    put(static_cast<std::uint8_t>(face.size()));
    for (const std::int32_t i : face) put(i);
    if (face_extras) put(std::uint8_t{2}), put(0.25f), put(0.75f);
    if (ascii) out.push_back('\n');
  }
  return out;
}

// The binary reader (ply_codec.cpp) against OpenMesh's, which still reads ascii PLY: the same fans
// and the same dropped face; the binary one keeps the coordinates' double precision in either byte
// order, and reads the faces' other properties past.
TEST(IoPly, BinaryReaderFansAndDropsAsOpenMeshAndKeepsDoubles) {
  const Mesh openmesh = read_mesh(ply_with_extras(true, false, false), MeshFormat::Ply);
  Triangles expected(5, 3);
  expected << 0, 1, 2, 0, 2, 3, 1, 4, 5, 1, 5, 6, 1, 6, 2;
  EXPECT_EQ(openmesh.faces, expected);
  for (const bool big_endian : {false, true})
    for (const bool face_extras : {false, true}) {
      const Mesh m = read_mesh(ply_with_extras(false, big_endian, face_extras), MeshFormat::Ply);
      EXPECT_EQ(m.faces, expected) << big_endian << face_extras;
      EXPECT_EQ(m.vertices(1, 0), 1.123456789012);
      EXPECT_EQ(m.vertices(3, 2), 1e-9);
      EXPECT_EQ(m.vertices.row(6), Eigen::RowVector3d(2, 1.5, -3.25));
      ASSERT_EQ(openmesh.num_vertices(), m.num_vertices());
      EXPECT_LT((openmesh.vertices - m.vertices).cwiseAbs().maxCoeff(), 1e-6);  // OpenMesh rounds to float
    }

  std::vector<std::uint8_t> short_by_one = ply_with_extras(false, false, true);
  short_by_one.pop_back();
  EXPECT_EQ(test::thrown_kind([&] { read_mesh(short_by_one, MeshFormat::Ply); }), ErrorKind::InvalidInput);
  InputLimits four_triangles;
  four_triangles.max_faces = 4;
  EXPECT_EQ(test::thrown_kind([&] { read_mesh(ply_with_extras(false, false, true), MeshFormat::Ply, four_triangles); }),
            ErrorKind::TooLarge);
}

// What OpenMesh's TriMesh made of polygons (checked against it when read_obj replaced it): a fan from
// the first corner; negative indices count back from the last vertex so far; vt/vn slots ignored.
TEST(IoObj, PolygonsFanFromTheirFirstCorner) {
  const std::string obj =
      "mtllib none.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0.5 0\nvt 0 0\nvn 0 0 1\n"
      "f 1/1 2/1 3/1 4/1\nf -4//1 5//1 -3//1\ng part\nf 1 2 3 4 5\n";
  const Mesh m = read_mesh(std::vector<std::uint8_t>(obj.begin(), obj.end()), MeshFormat::Obj);
  EXPECT_EQ(m.num_vertices(), 5);
  Triangles expected(6, 3);
  expected << 0, 1, 2, 0, 2, 3, 1, 4, 2, 0, 1, 2, 0, 2, 3, 0, 3, 4;
  EXPECT_EQ(m.faces, expected);
  EXPECT_EQ(m.vertices.row(4), Eigen::RowVector3d(2, 0.5, 0));
}

TEST(IoDraco, DefaultBitsMeetTheTolerance) {
  const Mesh mesh = sphere300();
  const Mesh back = read_mesh(write_mesh(mesh, MeshFormat::Draco), MeshFormat::Draco);
  const double err = std::max(max_nearest_distance(mesh, back), max_nearest_distance(back, mesh));
  EXPECT_LT(err, 0.0041);  // theory sqrt(3)/2 * 300/(2^16 - 1) = 0.0040 mm
  MeshWriteOptions coarse;
  coarse.draco_position_bits = 11;
  const Mesh rough = read_mesh(write_mesh(mesh, MeshFormat::Draco, coarse), MeshFormat::Draco);
  const double err11 = max_nearest_distance(mesh, rough);
  EXPECT_GT(err11, 0.01);
  EXPECT_LT(err11, 0.127);
}

TEST(IoDraco, RejectsAbsurdOptions) {
  const Mesh mesh = test::icosphere(1.0, 1);
  for (auto [bits, speed] : {std::pair{0, 5}, std::pair{31, 5}, std::pair{16, 11}, std::pair{16, -1}}) {
    MeshWriteOptions o;
    o.draco_position_bits = bits;
    o.draco_encoding_speed = speed;
    try {
      write_mesh(mesh, MeshFormat::Draco, o);
      ADD_FAILURE() << "accepted bits " << bits << " speed " << speed;
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
    }
  }
  MeshWriteOptions fastest;  // speed 10 must stay Edgebreaker (much smaller than sequential)
  fastest.draco_encoding_speed = fastest.draco_decoding_speed = 10;
  const Mesh big = test::icosphere(100.0, 5);
  EXPECT_LT(write_mesh(big, MeshFormat::Draco, fastest).size(), big.num_vertices() * 6);
}

TEST(IoFiles, WriteAndReadEveryExtension) {
  const Mesh mesh = test::icosphere(20.0, 2);
  const auto dir = test::temp_dir();
  for (const char* ext : {".ply", ".stl", ".obj", ".off", ".drc"}) {
    const auto path = dir / (std::string("mesh") + ext);
    write_mesh_file(mesh, path);
    const Mesh back = read_mesh_file(path);
    EXPECT_EQ(back.num_faces(), mesh.num_faces()) << ext;
    // Without a known extension the bytes are sniffed.
    const auto renamed = dir / (std::string("mesh_") + (ext + 1) + ".bin");
    std::filesystem::copy_file(path, renamed, std::filesystem::copy_options::overwrite_existing);
    EXPECT_EQ(read_mesh_file(renamed).num_faces(), mesh.num_faces()) << ext;
  }
  EXPECT_THROW(write_mesh_file(mesh, dir / "mesh.xyz"), Error);
  try {
    read_mesh_file(dir / "missing.ply");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
  }
  InputLimits tiny;
  tiny.max_input_bytes = 10;
  try {
    read_mesh_file(dir / "mesh.ply", tiny);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::TooLarge);
  }
}

TEST(IoFormats, NamesAndSniffing) {
  EXPECT_EQ(mesh_format_from_name(".PLY"), MeshFormat::Ply);
  EXPECT_EQ(mesh_format_from_name("draco"), MeshFormat::Draco);
  EXPECT_EQ(mesh_format_from_name("drc"), MeshFormat::Draco);
  EXPECT_EQ(mesh_format_from_path("a/b/c.Stl"), MeshFormat::Stl);
  EXPECT_EQ(mesh_format_from_name("vtk"), std::nullopt);
  auto bytes = [](std::string_view s) { return std::vector<std::uint8_t>(s.begin(), s.end()); };
  EXPECT_EQ(sniff_mesh_format(bytes("# made by hand\nv 0 0 0\n")), MeshFormat::Obj);
  EXPECT_EQ(sniff_mesh_format(bytes("OFF\n3 1 0\n")), MeshFormat::Off);
  EXPECT_EQ(sniff_mesh_format(bytes("  solid x\n")), MeshFormat::Stl);
  EXPECT_EQ(sniff_mesh_format(bytes("hello world")), std::nullopt);
  // A binary STL whose header starts with "solid" is still binary by the size rule.
  std::vector<std::uint8_t> stl(84 + 50, 0);
  std::memcpy(stl.data(), "solid trap", 10);
  stl[80] = 1;
  EXPECT_EQ(sniff_mesh_format(stl), MeshFormat::Stl);
}

TEST(IoWrite, SanitizesInputAndKeepsNonManifoldFaces) {
  Mesh bad = test::icosphere(1.0, 1);
  bad.vertices(3, 1) = std::nan("");
  EXPECT_THROW(write_mesh(bad, MeshFormat::Ply), Error);
  Mesh out_of_range = test::icosphere(1.0, 1);
  out_of_range.faces(2, 0) = static_cast<std::int32_t>(out_of_range.num_vertices());
  EXPECT_THROW(write_mesh(out_of_range, MeshFormat::Obj), Error);
  EXPECT_THROW(write_mesh(Mesh{}, MeshFormat::Stl), Error);

  Mesh fin;  // three faces on one edge: OpenMesh would refuse the third without vertex copies
  fin.vertices.resize(5, 3);
  fin.vertices << 0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1;
  fin.faces.resize(3, 3);
  fin.faces << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  for (MeshFormat f : {MeshFormat::Ply, MeshFormat::Obj, MeshFormat::Off, MeshFormat::Stl, MeshFormat::Draco})
    EXPECT_EQ(read_mesh(write_mesh(fin, f), f).num_faces(), 3u) << to_string(f);
}

// Fuzzer find (read_mesh_fuzzer): an OBJ face naming one vertex twice decoded fine, and writing it
// through OpenMesh tripped an assertion in add_face (abort). Every writer keeps such a face now, and
// every reader takes one without a crash.
TEST(IoWrite, FacesNamingAVertexTwiceAreKept) {
  const std::string obj = "mtllib /dev/zero\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 2 2 3\n";
  const Mesh found = read_mesh(std::vector<std::uint8_t>(obj.begin(), obj.end()), MeshFormat::Obj);
  ASSERT_EQ(found.num_faces(), 1u);
  EXPECT_EQ(found.faces.row(0), Eigen::RowVector3i(1, 1, 2));
  EXPECT_FALSE(write_mesh(found, MeshFormat::Ply).empty());

  Mesh m;
  m.vertices.resize(4, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 1, 3, 3;
  for (MeshFormat f : {MeshFormat::Ply, MeshFormat::Obj, MeshFormat::Off, MeshFormat::Stl, MeshFormat::Draco}) {
    const std::vector<std::uint8_t> bytes = write_mesh(m, f);
    // STL welds the degenerate facet's corners and drops it, Draco's Edgebreaker drops it; the others
    // keep both faces.
    const bool drops = f == MeshFormat::Stl || f == MeshFormat::Draco;
    EXPECT_EQ(read_mesh(bytes, f).num_faces(), drops ? 1u : 2u) << to_string(f);
  }
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 1 1 2\n";
  const std::string off = "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 2 2 1\n";
  for (const auto& [text, format] : {std::pair{ply, MeshFormat::Ply}, std::pair{off, MeshFormat::Off}}) {
    try {
      EXPECT_GE(read_mesh(std::vector<std::uint8_t>(text.begin(), text.end()), format).num_faces(), 1u);
    } catch (const Error&) {  // refusing is fine too; aborting is not
    }
  }
}

TEST(IoWrite, CommentsLandInTheHeader) {
  MeshWriteOptions o;
  o.comment = "frame RAS\nsecond line";
  const Mesh mesh = test::icosphere(1.0, 1);
  const auto ply = write_mesh(mesh, MeshFormat::Ply, o);
  const std::string head(ply.begin(), ply.begin() + 200);
  EXPECT_NE(head.find("comment frame RAS second line\n"), std::string::npos);
  EXPECT_EQ(read_mesh(ply, MeshFormat::Ply).num_faces(), mesh.num_faces());
  const auto stl = write_mesh(mesh, MeshFormat::Stl, o);
  EXPECT_EQ(std::string(stl.begin(), stl.begin() + 18), "medmesh: frame RAS");
  const auto obj = write_mesh(mesh, MeshFormat::Obj, o);
  EXPECT_EQ(std::string(obj.begin(), obj.begin() + 12), "# frame RAS ");
}

// 3D Slicer takes the coordinate system from a SPACE= marker in the header (LPS when absent).
TEST(IoWrite, KnownFrameIsMarkedForSlicer) {
  MeshWriteOptions o;
  o.comment = "source=test";
  Mesh mesh = test::icosphere(1.0, 1);
  mesh.frame = WorldFrame::LPS;
  const auto stl = write_mesh(mesh, MeshFormat::Stl, o);
  EXPECT_EQ(std::string(stl.begin(), stl.begin() + 30), "medmesh: SPACE=LPS source=test");
  mesh.frame = WorldFrame::RAS;
  const auto obj = write_mesh(mesh, MeshFormat::Obj);
  EXPECT_EQ(std::string(obj.begin(), obj.begin() + 12), "# SPACE=RAS\n");
  const auto ply = write_mesh(mesh, MeshFormat::Ply);
  EXPECT_NE(std::string(ply.begin(), ply.begin() + 200).find("comment SPACE=RAS\n"), std::string::npos);
  mesh.frame = WorldFrame::Unknown;
  const auto unmarked = write_mesh(mesh, MeshFormat::Obj);
  EXPECT_EQ(std::string(unmarked.begin(), unmarked.end()).find("SPACE="), std::string::npos);
}

TEST(IoConcurrency, ParallelReadsAndWritesAgree) {
  // ASan's allocator is not fork-safe while other threads allocate: a forked decode can then hang
  // until the sandbox's wall-clock kill. Concurrent sandboxed reads run in non-ASan builds only.
  const bool fork_while_threads_allocate = sandbox_caps_memory();
  const Mesh mesh = test::icosphere(10.0, 3);
  const auto ply = write_mesh(mesh, MeshFormat::Ply);
  const auto obj = write_mesh(mesh, MeshFormat::Obj);
  std::vector<std::thread> threads;
  std::atomic<int> good{0};
  for (int t = 0; t < 6; ++t)
    threads.emplace_back([&, t] {
      for (int i = 0; i < 5; ++i) {
        const Mesh m = read_mesh(t % 2 ? ply : obj, std::nullopt, {},
                                 DecodeOptions{.sandboxed = t >= 4 && fork_while_threads_allocate});
        const auto again = write_mesh(m, t % 2 ? MeshFormat::Ply : MeshFormat::Obj);
        if (m.faces == mesh.faces && again == (t % 2 ? ply : obj)) ++good;
      }
    });
  for (auto& th : threads) th.join();
  EXPECT_EQ(good.load(), 30);
}

}  // namespace
}  // namespace medmesh::io
