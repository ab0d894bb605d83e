#pragma once
// Internal to the io module: the in-process codecs behind read_mesh/write_mesh and the header
// checks that bound every allocation by the input size and InputLimits before a parser runs.
#include <cstdint>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "medmesh/io/mesh_io.hpp"

namespace medmesh::io::detail {

// Decodes without a sandbox: checks headers, parses, verifies counts. Throws Error.
Mesh decode_in_process(std::span<const std::uint8_t> bytes, MeshFormat format, const InputLimits& limits,
                       bool lock_openmesh = true);

// Serializes every OpenMesh IO call: its readers and writers are singletons with per-call state.
std::mutex& openmesh_io_mutex();

Mesh decode_openmesh(std::span<const std::uint8_t> bytes, MeshFormat format, const InputLimits& limits,
                     bool lock_openmesh);
Mesh decode_draco(std::span<const std::uint8_t> bytes, const InputLimits& limits);
// A binary STL that check_stl accepted (stl_codec.cpp); STL given to decode_openmesh is ascii.
Mesh decode_binary_stl(std::span<const std::uint8_t> bytes);
std::vector<std::uint8_t> encode_openmesh(const Mesh& mesh, MeshFormat format, const MeshWriteOptions& options);
std::vector<std::uint8_t> encode_draco(const Mesh& mesh, const MeshWriteOptions& options);

// Header pre-parsers (input_checks.cpp). Each throws InvalidInput for lying or truncated
// headers, TooLarge for counts over the limits, UnsupportedFormat for variants we refuse.
struct PlyProperty {
  std::string_view type;        // scalar type, or the item type of a list
  std::string_view count_type;  // empty for scalars
  std::string_view name;
  bool face_indices = false;
};
struct PlyElement {
  std::string_view name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};
struct PlyHeader {
  std::vector<PlyElement> elements;  // the vertex element, then the face element (views into the file)
  bool ascii = false, big_endian = false;
  std::size_t size = 0;  // bytes up to the body
};
// Throws InvalidInput "PLY: <what>".
[[noreturn]] void bad_ply(const std::string& what);
// The header alone: counts checked against the limits, the face element has vertex indices.
PlyHeader check_ply_header(std::span<const std::uint8_t> bytes, const InputLimits& limits);
// Header and body; returns the file with a header regenerated from the validated one.
std::string check_ply(std::span<const std::uint8_t> bytes, const InputLimits& limits);
// A binary PLY whose vertex element holds only scalars, x, y and z among them (ply_codec.cpp),
// checked as check_ply checks the body; nullopt for any other layout (OpenMesh reads those).
std::optional<Mesh> decode_binary_ply(std::span<const std::uint8_t> bytes, const PlyHeader& header,
                                      const InputLimits& limits);
// Returns true for binary STL (size == 84 + 50 n), false for ascii.
bool check_stl(std::span<const std::uint8_t> bytes, const InputLimits& limits);
// Validates and reads positions and faces (polygons fanned from their first corner, as OpenMesh's
// TriMesh does; texture coordinates, normals and materials ignored, so no file it names is opened).
Mesh read_obj(std::span<const std::uint8_t> bytes, const InputLimits& limits);
void check_off(std::span<const std::uint8_t> bytes, const InputLimits& limits);

// Throws unless the result respects the limits and has faces; a decoder's last step.
void check_decoded(const Mesh& mesh, const InputLimits& limits, const char* format_name);

}  // namespace medmesh::io::detail
