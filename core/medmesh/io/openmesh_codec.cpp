// Reads PLY, ascii STL and OFF, and writes every OpenMesh format, through OpenMesh 9 streams (binary STL
// and OBJ are read by stl_codec.cpp and read_obj). OpenMesh's readers and writers are singletons with
// per-call state (docs/architecture.md, "Third-party libraries"), so every call holds one global mutex.
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <mutex>
#include <new>
#include <sstream>

#include "medmesh/error.hpp"
#include "medmesh/io/codecs.hpp"

namespace medmesh::io::detail {
namespace {

struct Traits : OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;  // mm coordinates keep double precision
  using Normal = OpenMesh::Vec3d;
};
using OmMesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;

// Unlocked when the caller is a sandbox child: it is single-threaded, and the parent held the
// mutex across fork() so the singletons were copied in a consistent state.
std::unique_lock<std::mutex> lock_openmesh_io(bool lock) {
  static std::once_flag quiet;
  std::unique_lock<std::mutex> guard(openmesh_io_mutex(), std::defer_lock);
  if (lock) guard.lock();
  std::call_once(quiet, [] {  // a library must not chatter on stderr
    omlog().disable();
    omout().disable();
    omerr().disable();
  });
  return guard;
}

const char* extension(MeshFormat format) {
  switch (format) {
    case MeshFormat::Ply: return ".ply";
    case MeshFormat::Obj: return ".obj";
    case MeshFormat::Stl: return ".stl";
    case MeshFormat::Off: return ".off";
    case MeshFormat::Draco: break;
  }
  throw Error(ErrorKind::Internal, "OpenMesh codec asked for Draco");
}

Mesh to_arrays(const OmMesh& om) {
  Mesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(om.n_vertices()), 3);
  for (std::size_t i = 0; i < om.n_vertices(); ++i) {
    const auto& p = om.points()[i];
    mesh.vertices.row(static_cast<Eigen::Index>(i)) << p[0], p[1], p[2];
  }
  mesh.faces.resize(static_cast<Eigen::Index>(om.n_faces()), 3);
  Eigen::Index f = 0;
  for (const auto fh : om.faces()) {
    int k = 0;
    for (const auto vh : om.fv_range(fh)) {
      if (k < 3) mesh.faces(f, k) = vh.idx();
      ++k;
    }
    if (k != 3) throw Error(ErrorKind::Internal, "OpenMesh produced a non-triangle face");
    ++f;
  }
  return mesh;
}

// OpenMesh refuses faces that would make an edge or vertex non-manifold; such faces get their
// own copies of the vertices (as OpenMesh's importer does) so that no face is lost on writing.
OmMesh to_openmesh(const Mesh& mesh) {
  OmMesh om;
  om.reserve(mesh.num_vertices(), 3 * mesh.num_faces(), mesh.num_faces());
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i)
    om.add_vertex(OmMesh::Point(mesh.vertices(i, 0), mesh.vertices(i, 1), mesh.vertices(i, 2)));
  // A face OpenMesh cannot attach (non-manifold there, or naming one vertex twice, which trips an
  // assertion inside add_face) is written on copies of its vertices: the file keeps every face.
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    OmMesh::VertexHandle v[3];
    for (int k = 0; k < 3; ++k) v[k] = OmMesh::VertexHandle(mesh.faces(f, k));
    const bool repeats = v[0] == v[1] || v[1] == v[2] || v[0] == v[2];
    if (!repeats && om.add_face(v[0], v[1], v[2]).is_valid()) continue;
    for (int k = 0; k < 3; ++k) v[k] = om.add_vertex(OmMesh::Point(om.point(v[k])));
    om.add_face(v[0], v[1], v[2]);
  }
  return om;
}

}  // namespace

std::mutex& openmesh_io_mutex() {
  static std::mutex m;
  return m;
}

Mesh decode_openmesh(std::span<const std::uint8_t> bytes, MeshFormat format, const InputLimits& limits,
                     bool lock_openmesh) {
  OpenMesh::IO::Options options;
  std::string text;
  switch (format) {
    case MeshFormat::Ply: text = check_ply(bytes, limits); break;
    case MeshFormat::Stl: break;  // ascii: decode_in_process checked it and read binary STL itself
    case MeshFormat::Off: check_off(bytes, limits); break;
    case MeshFormat::Obj:
    case MeshFormat::Draco: throw Error(ErrorKind::Internal, "OBJ and Draco are read by their own codecs");
  }
  if (text.empty()) text.assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  std::istringstream in(std::move(text), std::ios::binary);
  const char* name = to_string(format);
  OmMesh om;
  try {
    auto guard = lock_openmesh_io(lock_openmesh);
    if (!OpenMesh::IO::read_mesh(om, in, extension(format), options))
      throw Error(ErrorKind::InvalidInput, std::string("the ") + name + " reader rejected the input");
  } catch (const std::bad_alloc&) {
    throw Error(ErrorKind::TooLarge, std::string("out of memory while decoding ") + name);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(ErrorKind::InvalidInput, std::string("malformed ") + name + ": " + e.what());
  }
  Mesh mesh = to_arrays(om);
  check_decoded(mesh, limits, name);
  return mesh;
}

std::vector<std::uint8_t> encode_openmesh(const Mesh& mesh, MeshFormat format, const MeshWriteOptions& options) {
  const OmMesh om = to_openmesh(mesh);
  OpenMesh::IO::Options om_options;
  const bool binary = options.binary && (format == MeshFormat::Ply || format == MeshFormat::Stl);
  if (binary) om_options += OpenMesh::IO::Options::Binary;
  if (binary && format == MeshFormat::Ply) om_options += OpenMesh::IO::Options::LSB;
  std::ostringstream out(std::ios::binary);
  {
    auto guard = lock_openmesh_io(true);
    // 10 significant digits: 1e-6 mm at patient coordinates of ±1000 mm.
    if (!OpenMesh::IO::write_mesh(om, out, extension(format), om_options, 10))
      throw Error(ErrorKind::Internal, std::string("OpenMesh failed to write ") + to_string(format));
  }
  const std::string s = std::move(out).str();
  std::vector<std::uint8_t> bytes(s.begin(), s.end());
  // 3D Slicer reads the coordinate system from a SPACE=LPS / SPACE=RAS marker in the header of
  // STL, OBJ and PLY files (and assumes LPS without one).
  std::string comment = options.comment;
  if (mesh.frame != WorldFrame::Unknown)
    comment = "SPACE=" + std::string(to_string(mesh.frame)) + (comment.empty() ? "" : " " + comment);
  for (char& c : comment)
    if (c == '\n' || c == '\r') c = ' ';
  if (format == MeshFormat::Stl && binary && bytes.size() >= 84) {
    // The 80-byte header must not start with "solid" or readers take the file for ascii.
    std::string header = comment.empty() ? "medmesh binary STL" : "medmesh: " + comment;
    header.resize(80, ' ');
    std::copy(header.begin(), header.end(), bytes.begin());
  }
  if (comment.empty()) return bytes;

  // Provenance comment where the format has a place for it.
  auto insert = [&](std::size_t at, const std::string& line) {
    bytes.insert(bytes.begin() + static_cast<std::ptrdiff_t>(at), line.begin(), line.end());
  };
  if (format == MeshFormat::Ply) {
    const std::string_view head(reinterpret_cast<const char*>(bytes.data()), std::min<std::size_t>(bytes.size(), 4096));
    const std::size_t format_line = head.find("\nformat ");
    const std::size_t end = format_line == std::string_view::npos ? format_line : head.find('\n', format_line + 1);
    if (end != std::string_view::npos) insert(end + 1, "comment " + comment + "\n");
  } else if (format == MeshFormat::Obj) {
    insert(0, "# " + comment + "\n");
  }
  return bytes;
}

}  // namespace medmesh::io::detail
