// Header pre-parsers for the OpenMesh formats: OpenMesh allocates what a header claims (a PLY
// header claiming 4e9 vertices throws bad_alloc), so counts are checked against the payload size
// and InputLimits first (ecosystem-notes §3.3).
#include <charconv>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/io/codecs.hpp"

namespace medmesh::io::detail {
namespace {

using Bytes = std::span<const std::uint8_t>;

std::string_view as_text(Bytes bytes) {
  return {reinterpret_cast<const char*>(bytes.data()), bytes.size()};
}

// Splits off the next line (without '\n' and a trailing '\r').
std::string_view next_line(std::string_view& text) {
  const std::size_t end = std::min(text.find('\n'), text.size());
  std::string_view line = text.substr(0, end);
  text.remove_prefix(std::min(end + 1, text.size()));
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    const std::size_t b = line.find_first_not_of(" \t\r", i);
    if (b == std::string_view::npos) break;
    const std::size_t e = std::min(line.find_first_of(" \t\r", b), line.size());
    out.push_back(line.substr(b, e - b));
    i = e;
  }
  return out;
}

template <class T>
bool parse_number(std::string_view s, T& value) {
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  return ec == std::errc() && ptr == s.data() + s.size();
}

std::uint64_t saturating_mul(std::uint64_t a, std::uint64_t b) {
  std::uint64_t r = 0;
  return __builtin_mul_overflow(a, b, &r) ? UINT64_MAX : r;
}
std::uint64_t saturating_add(std::uint64_t a, std::uint64_t b) {
  std::uint64_t r = 0;
  return __builtin_add_overflow(a, b, &r) ? UINT64_MAX : r;
}

void check_counts(std::uint64_t vertices, std::uint64_t faces, const InputLimits& limits,
                  const char* format) {
  if (vertices > limits.max_vertices)
    throw Error(ErrorKind::TooLarge, std::string(format) + " header claims " +
                                         std::to_string(vertices) + " vertices, over the limit of " +
                                         std::to_string(limits.max_vertices));
  if (faces > limits.max_faces)
    throw Error(ErrorKind::TooLarge, std::string(format) + " header claims " +
                                         std::to_string(faces) + " faces, over the limit of " +
                                         std::to_string(limits.max_faces));
}

void check_payload(std::uint64_t needed, std::uint64_t available, const char* format) {
  if (needed > available)
    throw Error(ErrorKind::InvalidInput,
                std::string(format) + " header claims elements needing at least " +
                    std::to_string(needed) + " bytes but only " + std::to_string(available) +
                    " follow (truncated or lying header)");
}

int ply_type_size(std::string_view t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" ||
      t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

[[noreturn]] void bad_ply(const std::string& what) {
  throw Error(ErrorKind::InvalidInput, "PLY header: " + what);
}

}  // namespace

void check_ply(Bytes bytes, const InputLimits& limits) {
  constexpr std::size_t kMaxHeader = 1 << 16;
  std::string_view text = as_text(bytes.first(std::min(bytes.size(), kMaxHeader)));
  if (next_line(text) != "ply") bad_ply("missing 'ply' magic line");

  struct Element {
    std::string_view name;
    std::uint64_t count = 0;
    std::uint64_t min_binary = 0;  // bytes per item at least
    std::uint64_t min_ascii = 0;
  };
  std::vector<Element> elements;
  bool ascii = false, have_format = false, ended = false;
  while (!text.empty()) {
    const auto t = tokens(next_line(text));
    if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "end_header") {
      ended = true;
      break;
    }
    if (t[0] == "format") {
      if (t.size() < 2) bad_ply("incomplete format line");
      if (t[1] == "ascii") ascii = true;
      else if (t[1] != "binary_little_endian" && t[1] != "binary_big_endian")
        bad_ply("unknown format '" + std::string(t[1]) + "'");
      have_format = true;
    } else if (t[0] == "element") {
      Element e;
      if (t.size() != 3 || !parse_number(t[2], e.count)) bad_ply("malformed element line");
      e.name = t[1];
      elements.push_back(e);
    } else if (t[0] == "property") {
      if (elements.empty()) bad_ply("property before any element");
      Element& e = elements.back();
      if (t.size() == 5 && t[1] == "list") {
        const int count_size = ply_type_size(t[2]), item_size = ply_type_size(t[3]);
        if (count_size == 0 || item_size == 0) bad_ply("unknown list type");
        // A face needs at least three indices; other lists may be empty.
        const bool face_list = e.name == "face" &&
                               (t[4] == "vertex_indices" || t[4] == "vertex_index");
        const int min_items = face_list ? 3 : 0;
        e.min_binary += count_size + min_items * item_size;
        e.min_ascii += 2 * (1 + min_items);
      } else if (t.size() == 3) {
        const int size = ply_type_size(t[1]);
        if (size == 0) bad_ply("unknown property type '" + std::string(t[1]) + "'");
        e.min_binary += size;
        e.min_ascii += 2;  // a digit and a separator
      } else {
        bad_ply("malformed property line");
      }
    } else {
      bad_ply("unexpected line '" + std::string(t[0]) + "'");
    }
  }
  if (!ended) bad_ply("no end_header within the first 64 KiB");
  if (!have_format) bad_ply("no format line");

  std::uint64_t vertices = 0, faces = 0, needed = 0;
  bool have_vertex = false;
  for (const Element& e : elements) {
    if (e.name == "vertex") vertices = e.count, have_vertex = true;
    if (e.name == "face") faces = e.count;
    needed = saturating_add(needed, saturating_mul(e.count, ascii ? e.min_ascii : e.min_binary));
  }
  if (!have_vertex) bad_ply("no vertex element");
  check_counts(vertices, faces, limits, "PLY");
  const std::size_t header_size =
      static_cast<std::size_t>(text.data() - reinterpret_cast<const char*>(bytes.data()));
  check_payload(needed, bytes.size() - header_size, "PLY");
  if (faces == 0) throw Error(ErrorKind::Unusable, "PLY file has no faces");
}

bool check_stl(Bytes bytes, const InputLimits& limits) {
  if (bytes.size() >= 84) {
    std::uint32_t n = 0;
    std::memcpy(&n, bytes.data() + 80, 4);
    const std::uint64_t expected = 84 + 50 * std::uint64_t{n};
    if (bytes.size() == expected) {
      check_counts(0, n, limits, "binary STL");
      if (n == 0) throw Error(ErrorKind::Unusable, "binary STL has no triangles");
      return true;
    }
  }
  std::string_view text = as_text(bytes);
  const std::size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string_view::npos && text.substr(first, 5) == "solid") {
    std::uint64_t facets = 0;
    for (std::size_t pos = text.find("endfacet"); pos != std::string_view::npos;
         pos = text.find("endfacet", pos + 8))
      ++facets;
    check_counts(0, facets, limits, "ascii STL");
    if (facets == 0) throw Error(ErrorKind::Unusable, "ascii STL has no facets");
    const std::size_t last = text.find_last_not_of(" \t\r\n");
    const std::size_t line = text.find_last_of('\n', last);
    const std::string_view tail = text.substr(line == std::string_view::npos ? 0 : line + 1);
    if (tail.substr(tail.find_first_not_of(" \t"), 8) != "endsolid")
      throw Error(ErrorKind::InvalidInput, "ascii STL is truncated (no final 'endsolid')");
    return false;
  }
  if (bytes.size() < 84)
    throw Error(ErrorKind::InvalidInput,
                "STL input of " + std::to_string(bytes.size()) +
                    " bytes is neither ascii ('solid') nor a binary STL (84-byte minimum)");
  std::uint32_t n = 0;
  std::memcpy(&n, bytes.data() + 80, 4);
  throw Error(ErrorKind::InvalidInput,
              "binary STL header claims " + std::to_string(n) + " triangles (" +
                  std::to_string(84 + 50 * std::uint64_t{n}) + " bytes) but the input has " +
                  std::to_string(bytes.size()) + " bytes");
}

std::string check_obj(Bytes bytes, const InputLimits& limits) {
  std::string out(as_text(bytes));
  std::string_view text(out);
  std::uint64_t v = 0, vt = 0, vn = 0, triangles = 0;
  std::size_t line_no = 0;
  const char* base = out.data();
  while (!text.empty()) {
    const char* line_start = text.data();
    const std::string_view line = next_line(text);
    ++line_no;
    const auto t = tokens(line);
    if (t.empty()) continue;
    if (t[0] == "v") ++v;
    else if (t[0] == "vt") ++vt;
    else if (t[0] == "vn") ++vn;
    else if (t[0] == "mtllib" || t[0] == "usemtl") {
      out[static_cast<std::size_t>(line_start - base)] = '#';
    } else if (t[0] == "f") {
      if (t.size() < 4)
        throw Error(ErrorKind::InvalidInput,
                    "OBJ line " + std::to_string(line_no) + ": face with fewer than 3 vertices");
      for (std::size_t k = 1; k < t.size(); ++k) {
        std::string_view corner = t[k];
        const std::uint64_t counts[3] = {v, vt, vn};
        for (int slot = 0; slot < 3 && !corner.empty(); ++slot) {
          const std::size_t slash = std::min(corner.find('/'), corner.size());
          const std::string_view index = corner.substr(0, slash);
          corner.remove_prefix(std::min(slash + 1, corner.size()));
          if (index.empty() && slot > 0) continue;  // "1//3"
          std::int64_t i = 0;
          if (!parse_number(index, i) || i == 0 ||
              static_cast<std::uint64_t>(i < 0 ? -i : i) > counts[slot])
            throw Error(ErrorKind::InvalidInput,
                        "OBJ line " + std::to_string(line_no) + ": face index '" +
                            std::string(t[k]) + "' refers to no defined element");
        }
      }
      triangles += t.size() - 3;
    }
    check_counts(v, triangles, limits, "OBJ");
  }
  if (triangles == 0) throw Error(ErrorKind::Unusable, "OBJ file has no faces");
  return out;
}

void check_off(Bytes bytes, const InputLimits& limits) {
  std::string_view text = as_text(bytes);
  std::vector<std::string_view> header;
  // Header keyword, then "nv nf ne" possibly on the same line; '#' lines are comments.
  while (!text.empty() && header.size() < 4) {
    const std::string_view line = next_line(text);
    const std::size_t hash = line.find('#');
    for (std::string_view tok : tokens(line.substr(0, hash)))
      if (header.size() < 4) header.push_back(tok);
  }
  if (header.empty() || header[0].size() < 3 || header[0].substr(header[0].size() - 3) != "OFF")
    throw Error(ErrorKind::InvalidInput, "OFF header keyword missing");
  if (header[0].find('n') != std::string_view::npos || header[0].find('4') != std::string_view::npos)
    throw Error(ErrorKind::UnsupportedFormat, "OFF variants with other than 3 dimensions are not supported");
  if (header.size() > 1 && header[1] == "BINARY")
    throw Error(ErrorKind::UnsupportedFormat, "binary OFF is not supported");
  std::uint64_t nv = 0, nf = 0, ne = 0;
  if (header.size() < 4 || !parse_number(header[1], nv) || !parse_number(header[2], nf) ||
      !parse_number(header[3], ne))
    throw Error(ErrorKind::InvalidInput, "OFF header lacks the 'vertices faces edges' counts");
  check_counts(nv, nf, limits, "OFF");
  // Ascii minimum: "0 0 0\n" per vertex, "3 0 0 0\n" per face.
  check_payload(saturating_add(saturating_mul(nv, 6), saturating_mul(nf, 8)), text.size(), "OFF");
  if (nf == 0) throw Error(ErrorKind::Unusable, "OFF file has no faces");
}

void check_decoded(const Mesh& mesh, const InputLimits& limits, const char* format_name) {
  check_counts(mesh.num_vertices(), mesh.num_faces(), limits, format_name);
  if (mesh.num_faces() == 0)
    throw Error(ErrorKind::Unusable, std::string(format_name) + " input decoded to a mesh with no faces");
  const std::int64_t nv = static_cast<std::int64_t>(mesh.num_vertices());
  if (mesh.faces.size() > 0 && (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= nv))
    throw Error(ErrorKind::InvalidInput, std::string(format_name) + " input has face indices out of range");
  if (!mesh.vertices.allFinite())
    throw Error(ErrorKind::InvalidInput, std::string(format_name) + " input has non-finite coordinates");
}

}  // namespace medmesh::io::detail
