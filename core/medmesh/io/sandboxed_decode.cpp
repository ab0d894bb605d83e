// Vertices and faces across the sandbox: two counts, then the two arrays as they lie in memory.
#include "medmesh/io/sandboxed_decode.hpp"

namespace medmesh::io {
namespace {

void write_mesh_arrays(SandboxSink& sink, const Mesh& mesh) {
  sink.value(std::uint64_t{mesh.num_vertices()});
  sink.value(std::uint64_t{mesh.num_faces()});
  sink.write(mesh.vertices.data(), mesh.num_vertices() * 3 * sizeof(double));
  sink.write(mesh.faces.data(), mesh.num_faces() * 3 * sizeof(std::int32_t));
}

Mesh read_mesh_arrays(SandboxReader& reader, const InputLimits& limits) {
  const std::uint64_t nv = reader.count(limits.max_vertices, 3 * sizeof(double));
  const std::uint64_t nf = reader.count(limits.max_faces, 3 * sizeof(std::int32_t));
  Mesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(nv), 3);
  mesh.faces.resize(static_cast<Eigen::Index>(nf), 3);
  reader.read(mesh.vertices.data(), nv * 3 * sizeof(double));
  reader.read(mesh.faces.data(), nf * 3 * sizeof(std::int32_t));
  return mesh;
}

constexpr SandboxCodec<Mesh> kMeshCodec{write_mesh_arrays, read_mesh_arrays};

}  // namespace

Mesh sandboxed_decode(const std::function<Mesh()>& decode, const InputLimits& limits, std::string_view what,
                      std::mutex* hold_during_fork) {
  const std::uint64_t max_bytes = 16 + limits.max_vertices * 24 + limits.max_faces * 12;
  return run_sandboxed(decode, kMeshCodec, limits, max_bytes, what, hold_during_fork);
}

}  // namespace medmesh::io
