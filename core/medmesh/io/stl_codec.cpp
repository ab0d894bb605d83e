// Binary STL read without OpenMesh: its reader welds corners through a std::map and builds a
// half-edge mesh (4.4 s per 1M faces); here the corners are welded by one sort. Serial on purpose:
// decoders run in the sandbox's forked child, where TBB must not be used (its scheduler state is a
// copy of the parent's, whose worker threads may have held its locks at fork: one such decode
// hung until its timeout in the ASan CI run).
// Same result as OpenMesh's reader: exact float equality welds, vertices in order of first
// appearance, facets degenerate after welding dropped.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/io/codecs.hpp"

namespace medmesh::io::detail {
namespace {

constexpr std::size_t kHeaderBytes = 84;  // 80-byte header + uint32 triangle count
constexpr std::size_t kFacetBytes = 50;   // normal, three corners (12 floats) + uint16 attribute

struct Corner {
  float p[3];
  std::uint32_t index;  // position in the file: facet * 3 + k
};

bool before(const Corner& a, const Corner& b) {
  if (a.p[0] != b.p[0]) return a.p[0] < b.p[0];
  if (a.p[1] != b.p[1]) return a.p[1] < b.p[1];
  if (a.p[2] != b.p[2]) return a.p[2] < b.p[2];
  return a.index < b.index;
}

bool same_point(const Corner& a, const Corner& b) { return a.p[0] == b.p[0] && a.p[1] == b.p[1] && a.p[2] == b.p[2]; }

}  // namespace

Mesh decode_binary_stl(std::span<const std::uint8_t> bytes) {
  const std::size_t facets = (bytes.size() - kHeaderBytes) / kFacetBytes;
  const std::size_t corners = 3 * facets;
  // Corner and vertex numbers are 32-bit; only a limit raised far past its default gets here.
  if (corners > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw Error(ErrorKind::TooLarge,
                "binary STL of " + std::to_string(facets) + " facets exceeds 32-bit vertex indices");
  std::vector<Corner> sorted(corners);
  for (std::size_t f = 0; f < facets; ++f) {
    const std::uint8_t* record = bytes.data() + kHeaderBytes + f * kFacetBytes + 12;  // skip the normal
    for (std::size_t k = 0; k < 3; ++k) {
      Corner& c = sorted[3 * f + k];
      std::memcpy(c.p, record + 12 * k, sizeof c.p);
      c.index = static_cast<std::uint32_t>(3 * f + k);
    }
  }
  // A NaN would break the sort's ordering, so finiteness is checked first.
  for (const Corner& c : sorted)
    if (!std::isfinite(c.p[0]) || !std::isfinite(c.p[1]) || !std::isfinite(c.p[2]))
      throw Error(ErrorKind::InvalidInput, "binary STL input has non-finite coordinates");
  std::sort(sorted.begin(), sorted.end(), before);

  // first[c]: the earliest corner at c's position (the head of c's run in sorted order).
  std::vector<std::uint32_t> first(corners);
  for (std::size_t s = 0, head = 0; s < corners; ++s) {
    if (s == 0 || !same_point(sorted[s], sorted[s - 1])) head = s;
    first[sorted[s].index] = sorted[head].index;
  }
  Mesh mesh;
  std::vector<std::int32_t> vertex_of(corners, -1);
  std::int32_t vertices = 0;
  for (std::size_t c = 0; c < corners; ++c)
    if (first[c] == c) vertex_of[c] = vertices++;
  mesh.vertices.resize(vertices, 3);
  for (std::size_t c = 0; c < corners; ++c)
    if (vertex_of[c] >= 0) {
      const std::uint8_t* p = bytes.data() + kHeaderBytes + (c / 3) * kFacetBytes + 12 + 12 * (c % 3);
      float xyz[3];
      std::memcpy(xyz, p, sizeof xyz);
      mesh.vertices.row(vertex_of[c]) << xyz[0], xyz[1], xyz[2];
    }
  mesh.faces.resize(static_cast<Eigen::Index>(facets), 3);
  Eigen::Index kept = 0;
  for (std::size_t f = 0; f < facets; ++f) {
    const std::int32_t a = vertex_of[first[3 * f]], b = vertex_of[first[3 * f + 1]], c = vertex_of[first[3 * f + 2]];
    if (a == b || b == c || a == c) continue;
    mesh.faces.row(kept++) << a, b, c;
  }
  mesh.faces.conservativeResize(kept, 3);
  return mesh;
}

}  // namespace medmesh::io::detail
