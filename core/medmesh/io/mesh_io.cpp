// read_mesh / write_mesh: size limits, format resolution, the sandbox switch and writer
// sanitizing (finite coordinates, valid indices) in front of the per-format codecs.
#include "medmesh/io/mesh_io.hpp"

#include <fstream>

#include "medmesh/error.hpp"
#include "medmesh/io/codecs.hpp"
#include "medmesh/io/sandboxed_decode.hpp"

namespace medmesh::io {

namespace detail {

Mesh decode_in_process(std::span<const std::uint8_t> bytes, MeshFormat format, const InputLimits& limits,
                       bool lock_openmesh) {
  if (format == MeshFormat::Draco) return decode_draco(bytes, limits);
  if (format == MeshFormat::Obj) {
    Mesh mesh = read_obj(bytes, limits);
    check_decoded(mesh, limits, "OBJ");
    return mesh;
  }
  if (format == MeshFormat::Ply)
    if (std::optional<Mesh> mesh = decode_binary_ply(bytes, check_ply_header(bytes, limits), limits)) {
      check_decoded(*mesh, limits, "PLY");
      return std::move(*mesh);
    }
  if (format == MeshFormat::Stl && check_stl(bytes, limits)) {
    Mesh mesh = decode_binary_stl(bytes);
    check_decoded(mesh, limits, "binary STL");
    return mesh;
  }
  return decode_openmesh(bytes, format, limits, lock_openmesh);
}

}  // namespace detail

Mesh read_mesh(std::span<const std::uint8_t> bytes, std::optional<MeshFormat> format, const InputLimits& limits) {
  return read_mesh(bytes, format, limits, DecodeOptions{});
}

Mesh read_mesh(std::span<const std::uint8_t> bytes, std::optional<MeshFormat> format, const InputLimits& limits,
               const DecodeOptions& options) {
  if (bytes.empty()) throw Error(ErrorKind::InvalidInput, "empty mesh input");
  if (bytes.size() > limits.max_input_bytes)
    throw Error(ErrorKind::TooLarge, "mesh input of " + std::to_string(bytes.size()) + " bytes exceeds the limit of " +
                                         std::to_string(limits.max_input_bytes));
  if (!format) format = sniff_mesh_format(bytes);
  if (!format)
    throw Error(ErrorKind::UnsupportedFormat, "unrecognised mesh format (expected PLY, OBJ, STL, OFF or Draco)");
  const MeshFormat f = *format;
  if (!options.sandboxed) return detail::decode_in_process(bytes, f, limits);
  std::mutex* hold = f == MeshFormat::Draco ? nullptr : &detail::openmesh_io_mutex();
  return sandboxed_decode([&] { return detail::decode_in_process(bytes, f, limits, false); }, limits, to_string(f),
                          hold);
}

Mesh read_mesh_file(const std::filesystem::path& path, const InputLimits& limits, const DecodeOptions& options) {
  const std::vector<std::uint8_t> bytes = read_file_bytes(path, limits.max_input_bytes);
  auto format = mesh_format_from_path(path);
  if (!format) format = sniff_mesh_format(bytes);
  return read_mesh(bytes, format, limits, options);
}

std::vector<std::uint8_t> write_mesh(const Mesh& mesh, MeshFormat format, const MeshWriteOptions& options) {
  if (mesh.empty()) throw Error(ErrorKind::Unusable, "refusing to write a mesh with no faces");
  if (!mesh.vertices.allFinite()) throw Error(ErrorKind::InvalidArgument, "mesh has non-finite vertex coordinates");
  const auto nv = static_cast<std::int64_t>(mesh.num_vertices());
  if (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= nv)
    throw Error(ErrorKind::InvalidArgument, "mesh has face indices outside [0, " + std::to_string(nv) + ")");
  if (!options.vertex_labels.empty() &&
      (format != MeshFormat::Draco || options.vertex_labels.size() != mesh.num_vertices()))
    throw Error(ErrorKind::InvalidArgument, "vertex labels need the Draco format and one label per vertex");
  return format == MeshFormat::Draco ? detail::encode_draco(mesh, options)
                                     : detail::encode_openmesh(mesh, format, options);
}

void write_mesh_file(const Mesh& mesh, const std::filesystem::path& path, const MeshWriteOptions& options) {
  const auto format = mesh_format_from_path(path);
  if (!format)
    throw Error(ErrorKind::InvalidArgument,
                "cannot tell the mesh format from '" + path.string() + "' (use .ply, .obj, .stl, .off or .drc)");
  const std::vector<std::uint8_t> bytes = write_mesh(mesh, *format, options);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out.good()) throw Error(ErrorKind::Internal, "cannot write '" + path.string() + "'");
}

std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path, std::uint64_t max_bytes) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw Error(ErrorKind::InvalidArgument, "cannot read '" + path.string() + "': " + ec.message());
  if (size > max_bytes)
    throw Error(ErrorKind::TooLarge, "'" + path.string() + "' has " + std::to_string(size) +
                                         " bytes, over the limit of " + std::to_string(max_bytes));
  std::ifstream in(path, std::ios::binary);
  std::vector<std::uint8_t> bytes(size);
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size));
  if (!in || in.gcount() != static_cast<std::streamsize>(size))
    throw Error(ErrorKind::InvalidArgument, "cannot read '" + path.string() + "'");
  return bytes;
}

}  // namespace medmesh::io
