// Binary PLY read without OpenMesh: its reader builds a half-edge mesh face by face (add_face and
// its manifold tests; 0.4 s per 1M faces, bench/README.md) and rounds every coordinate to float.
// Here the records are copied into the arrays, coordinates at the file's own precision, with the
// body checked as check_ply checks it (same errors). As OpenMesh's importer, polygons are fanned
// from their first corner and a face naming a vertex twice is dropped; a face OpenMesh could not
// attach (non-manifold) got copies of its vertices, which mesh cleaning merges again
// (topology/mesh_cleaning.hpp), so here it keeps the file's vertices.
// Serial: decoders run in the sandbox's forked child, where TBB must not be used (stl_codec.cpp).
#include <algorithm>
#include <array>
#include <cstring>
#include <string>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/io/codecs.hpp"

namespace medmesh::io::detail {
namespace {

enum class Scalar : std::uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

// check_ply_header accepted the type names, so every one maps.
Scalar scalar_of(std::string_view t) {
  if (t == "char" || t == "int8") return Scalar::Int8;
  if (t == "uchar" || t == "uint8") return Scalar::UInt8;
  if (t == "short" || t == "int16") return Scalar::Int16;
  if (t == "ushort" || t == "uint16") return Scalar::UInt16;
  if (t == "int" || t == "int32") return Scalar::Int32;
  if (t == "uint" || t == "uint32") return Scalar::UInt32;
  if (t == "float" || t == "float32") return Scalar::Float32;
  return Scalar::Float64;
}

std::size_t size_of(Scalar s) {
  switch (s) {
    case Scalar::Int8:
    case Scalar::UInt8: return 1;
    case Scalar::Int16:
    case Scalar::UInt16: return 2;
    case Scalar::Int32:
    case Scalar::UInt32:
    case Scalar::Float32: return 4;
    case Scalar::Float64: break;
  }
  return 8;
}

template <class T>
T load(const std::uint8_t* bytes) {
  T v;
  std::memcpy(&v, bytes, sizeof v);
  return v;
}

// The value of type s at p; integers of up to 32 bits are exact in a double (host little-endian).
double read_scalar(const std::uint8_t* p, Scalar s, bool big_endian) {
  std::uint8_t b[8];
  const std::size_t n = size_of(s);
  for (std::size_t k = 0; k < n; ++k) b[k] = p[big_endian ? n - 1 - k : k];
  switch (s) {
    case Scalar::Int8: return load<std::int8_t>(b);
    case Scalar::UInt8: return load<std::uint8_t>(b);
    case Scalar::Int16: return load<std::int16_t>(b);
    case Scalar::UInt16: return load<std::uint16_t>(b);
    case Scalar::Int32: return load<std::int32_t>(b);
    case Scalar::UInt32: return load<std::uint32_t>(b);
    case Scalar::Float32: return load<float>(b);
    case Scalar::Float64: break;
  }
  return load<double>(b);
}

// Whether a polygon repeats a corner; `scratch` is reused across faces (no allocation per face).
bool names_a_vertex_twice(const std::vector<std::int32_t>& polygon, std::vector<std::int32_t>& scratch) {
  if (polygon.size() == 3) return polygon[0] == polygon[1] || polygon[1] == polygon[2] || polygon[0] == polygon[2];
  scratch.assign(polygon.begin(), polygon.end());
  std::sort(scratch.begin(), scratch.end());
  return std::adjacent_find(scratch.begin(), scratch.end()) != scratch.end();
}

struct Property {
  Scalar type;
  std::optional<Scalar> count;  // set for a list
  bool face_indices;
};

}  // namespace

std::optional<Mesh> decode_binary_ply(std::span<const std::uint8_t> bytes, const PlyHeader& header,
                                      const InputLimits& limits) {
  if (header.ascii) return std::nullopt;
  const PlyElement& vertex = header.elements.front();
  std::size_t stride = 0;
  std::array<std::size_t, 3> offset{};
  std::array<Scalar, 3> type{};
  std::array<bool, 3> found{};
  for (const PlyProperty& p : vertex.properties) {
    if (!p.count_type.empty()) return std::nullopt;  // a list in the vertex element
    const Scalar s = scalar_of(p.type);
    static constexpr std::array<std::string_view, 3> kAxes{"x", "y", "z"};
    for (std::size_t k = 0; k < 3; ++k)
      if (p.name == kAxes[k]) {
        offset[k] = stride;
        type[k] = s;
        found[k] = true;
      }
    stride += size_of(s);
  }
  if (!(found[0] && found[1] && found[2])) return std::nullopt;

  const bool big_endian = header.big_endian;
  const std::uint64_t vertices = vertex.count;
  std::size_t pos = header.size;
  const auto truncated = [](const PlyElement& e, std::uint64_t item) {
    bad_ply("data ends inside " + std::string(e.name) + " " + std::to_string(item) + " of " + std::to_string(e.count) +
            " (truncated or lying header)");
  };
  if ((bytes.size() - pos) / stride < vertices) truncated(vertex, (bytes.size() - pos) / stride);
  Mesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(vertices), 3);
  for (std::uint64_t v = 0; v < vertices; ++v, pos += stride)
    for (std::size_t k = 0; k < 3; ++k)
      mesh.vertices(static_cast<Eigen::Index>(v), static_cast<Eigen::Index>(k)) =
          read_scalar(bytes.data() + pos + offset[k], type[k], big_endian);

  const PlyElement& face = header.elements[1];
  std::vector<Property> properties;
  for (const PlyProperty& p : face.properties)
    properties.push_back({scalar_of(p.type),
                          p.count_type.empty() ? std::nullopt : std::optional<Scalar>(scalar_of(p.count_type)),
                          p.face_indices});
  std::vector<std::int32_t> corners, polygon, sorted;
  // A face takes at least 4 bytes (a count and three one-byte indices): the body bounds the
  // reservation, whatever the header claims.
  corners.reserve(3 * static_cast<std::size_t>(std::min<std::uint64_t>(face.count, (bytes.size() - pos) / 4)));
  for (std::uint64_t item = 0; item < face.count; ++item) {
    polygon.clear();
    for (const Property& p : properties) {
      const std::size_t size = size_of(p.type);
      if (!p.count) {
        if (bytes.size() - pos < size) truncated(face, item);
        pos += size;
        continue;
      }
      if (bytes.size() - pos < size_of(*p.count)) truncated(face, item);
      const auto count = static_cast<std::int64_t>(read_scalar(bytes.data() + pos, *p.count, big_endian));
      pos += size_of(*p.count);
      if (count < 0) bad_ply("negative list count in face");
      if (static_cast<std::uint64_t>(count) > (bytes.size() - pos) / size) truncated(face, item);
      if (p.face_indices) {
        if (count < 3 || static_cast<std::uint64_t>(count) > vertices)
          bad_ply("face " + std::to_string(item) + " has " + std::to_string(count) + " vertices");
        for (std::int64_t k = 0; k < count; ++k) {
          const double v = read_scalar(bytes.data() + pos + static_cast<std::size_t>(k) * size, p.type, big_endian);
          if (v < 0 || v >= static_cast<double>(vertices))
            bad_ply("face " + std::to_string(item) + " refers to vertex " + std::to_string(std::int64_t(v)) + " of " +
                    std::to_string(vertices));
          polygon.push_back(static_cast<std::int32_t>(v));
        }
      }
      pos += static_cast<std::size_t>(count) * size;
    }
    if (names_a_vertex_twice(polygon, sorted)) continue;  // OpenMesh drops such a face
    for (std::size_t k = 1; k + 1 < polygon.size(); ++k)
      corners.insert(corners.end(), {polygon[0], polygon[k], polygon[k + 1]});
    if (corners.size() / 3 > limits.max_faces)
      throw Error(ErrorKind::TooLarge,
                  "PLY faces make more than " + std::to_string(limits.max_faces) + " triangles, over the limit");
  }
  if (pos != bytes.size())
    bad_ply(std::to_string(bytes.size() - pos) + " bytes follow the last element the header declares");
  mesh.faces = Eigen::Map<const Triangles>(corners.data(), static_cast<Eigen::Index>(corners.size() / 3), 3);
  return mesh;
}

}  // namespace medmesh::io::detail
