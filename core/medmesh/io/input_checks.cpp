// Header pre-parsers for the OpenMesh formats: OpenMesh allocates what a header claims (a PLY
// header claiming 4e9 vertices throws bad_alloc), so counts are checked against the payload size
// and InputLimits first (docs/architecture.md, "Untrusted input"). OBJ is read here outright:
// the checker already parsed every number, and OpenMesh's reader took 4.6 s per 1M faces.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/io/codecs.hpp"

namespace medmesh::io::detail {
namespace {

using Bytes = std::span<const std::uint8_t>;

std::string_view as_text(Bytes bytes) { return {reinterpret_cast<const char*>(bytes.data()), bytes.size()}; }

// Splits off the next line (without '\n' and a trailing '\r').
std::string_view next_line(std::string_view& text) {
  const std::size_t end = std::min(text.find('\n'), text.size());
  std::string_view line = text.substr(0, end);
  text.remove_prefix(std::min(end + 1, text.size()));
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

// The whitespace-separated tokens of a line, into `out` (reused across lines: no allocation per line).
void tokens(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    const std::size_t b = line.find_first_not_of(" \t\r", i);
    if (b == std::string_view::npos) break;
    const std::size_t e = std::min(line.find_first_of(" \t\r", b), line.size());
    out.push_back(line.substr(b, e - b));
    i = e;
  }
}

std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  tokens(line, out);
  return out;
}

// Floating-point values must be finite: from_chars accepts "nan" and "inf", OpenMesh's stream
// readers do not, and after that failed extraction they read on with stale counts (a 200-byte
// ASCII PLY with nan took 10 s and 1.25 GB in the decoder child, depending on what memory held).
template <class T>
bool parse_number(std::string_view s, T& value) {
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if constexpr (std::is_floating_point_v<T>)
    if (!std::isfinite(value)) return false;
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

void check_counts(std::uint64_t vertices, std::uint64_t faces, const InputLimits& limits, const char* format) {
  if (vertices > limits.max_vertices)
    throw Error(ErrorKind::TooLarge, std::string(format) + " header claims " + std::to_string(vertices) +
                                         " vertices, over the limit of " + std::to_string(limits.max_vertices));
  if (faces > limits.max_faces)
    throw Error(ErrorKind::TooLarge, std::string(format) + " header claims " + std::to_string(faces) +
                                         " faces, over the limit of " + std::to_string(limits.max_faces));
}

void check_payload(std::uint64_t needed, std::uint64_t available, const char* format) {
  if (needed > available)
    throw Error(ErrorKind::InvalidInput, std::string(format) + " header claims elements needing at least " +
                                             std::to_string(needed) + " bytes but only " + std::to_string(available) +
                                             " follow (truncated or lying header)");
}

int ply_type_size(std::string_view t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

bool ply_integral(std::string_view t) {
  return ply_type_size(t) != 0 && t != "float" && t != "float32" && t != "double" && t != "float64";
}

// An integral PLY value of type t at p (host is little-endian).
std::int64_t ply_read_integer(const std::uint8_t* p, std::string_view t, bool big_endian) {
  std::uint8_t b[4] = {};
  const int size = ply_type_size(t);
  for (int k = 0; k < size; ++k) b[k] = p[big_endian ? size - 1 - k : k];
  const bool is_signed = t[0] != 'u';
  switch (size) {
    case 1: return is_signed ? std::int64_t{static_cast<std::int8_t>(b[0])} : std::int64_t{b[0]};
    case 2: {
      std::uint16_t v;
      std::memcpy(&v, b, 2);
      return is_signed ? std::int64_t{static_cast<std::int16_t>(v)} : std::int64_t{v};
    }
    default: {
      std::uint32_t v;
      std::memcpy(&v, b, 4);
      return is_signed ? std::int64_t{static_cast<std::int32_t>(v)} : std::int64_t{v};
    }
  }
}

// Next whitespace-separated token of an ascii body.
std::string_view next_token(std::string_view& text) {
  const std::size_t b = text.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) {
    text = {};
    return {};
  }
  const std::size_t e = std::min(text.find_first_of(" \t\r\n", b), text.size());
  const std::string_view token = text.substr(b, e - b);
  text.remove_prefix(e);
  return token;
}

// Walks the whole body, so OpenMesh only ever sees well-formed data: its readers loop on a failed
// stream for as many items as a list count claims, and allocate what a count claims.
std::uint64_t walk_ply_body(Bytes bytes, std::size_t offset, const std::vector<PlyElement>& elements, bool ascii,
                            bool big_endian, std::uint64_t vertices) {
  std::uint64_t triangles = 0;
  std::string_view text = as_text(bytes).substr(offset);
  std::size_t pos = offset;
  auto truncated = [](const PlyElement& e, std::uint64_t item) {
    bad_ply("data ends inside " + std::string(e.name) + " " + std::to_string(item) + " of " + std::to_string(e.count) +
            " (truncated or lying header)");
  };
  for (const PlyElement& e : elements)
    for (std::uint64_t item = 0; item < e.count; ++item)
      for (const PlyProperty& p : e.properties) {
        std::int64_t count = 1;
        if (!p.count_type.empty()) {
          if (ascii) {
            const std::string_view t = next_token(text);
            if (t.empty()) truncated(e, item);
            if (!parse_number(t, count)) bad_ply("list count '" + std::string(t) + "' is not an integer");
          } else {
            const std::size_t cs = static_cast<std::size_t>(ply_type_size(p.count_type));
            if (bytes.size() - pos < cs) truncated(e, item);
            count = ply_read_integer(bytes.data() + pos, p.count_type, big_endian);
            pos += cs;
          }
          if (count < 0) bad_ply("negative list count in " + std::string(e.name));
          if (p.face_indices) {
            if (count < 3 || static_cast<std::uint64_t>(count) > vertices)
              bad_ply("face " + std::to_string(item) + " has " + std::to_string(count) + " vertices");
            triangles += static_cast<std::uint64_t>(count) - 2;
          }
        }
        const std::size_t size = static_cast<std::size_t>(ply_type_size(p.type));
        if (!ascii) {
          if (saturating_mul(static_cast<std::uint64_t>(count), size) > bytes.size() - pos) truncated(e, item);
          if (p.face_indices)
            for (std::int64_t k = 0; k < count; ++k) {
              const std::int64_t v = ply_read_integer(bytes.data() + pos + k * size, p.type, big_endian);
              if (v < 0 || static_cast<std::uint64_t>(v) >= vertices)
                bad_ply("face " + std::to_string(item) + " refers to vertex " + std::to_string(v) + " of " +
                        std::to_string(vertices));
            }
          pos += static_cast<std::size_t>(count) * size;
          continue;
        }
        for (std::int64_t k = 0; k < count; ++k) {
          const std::string_view t = next_token(text);
          if (t.empty()) truncated(e, item);
          if (p.face_indices) {
            std::int64_t v = 0;
            if (!parse_number(t, v) || v < 0 || static_cast<std::uint64_t>(v) >= vertices)
              bad_ply("face " + std::to_string(item) + " has invalid vertex index '" + std::string(t) + "'");
          } else {
            double value = 0;
            if (!parse_number(t, value)) bad_ply(std::string("value '").append(t).append("' is not a finite number"));
          }
        }
      }
  // Bytes after the last element are junk or a header that undercounts; either way not this file.
  if (ascii ? !next_token(text).empty() : pos != bytes.size())
    bad_ply(ascii ? std::string("data follows the last element the header declares")
                  : std::to_string(bytes.size() - pos) + " bytes follow the last element the header declares");
  return triangles;
}

// The statements of the OBJ format besides v, vt, vn, f and the material ones handled above
// (grouping, display attributes, free-form geometry): accepted and ignored.
bool is_obj_statement(std::string_view keyword) {
  static constexpr std::string_view known[] = {
      "g",        "o",        "s",    "l",          "p",         "vp",    "mg",    "cstype", "deg", "bmat",   "step",
      "curv",     "curv2",    "surf", "parm",       "trim",      "hole",  "scrv",  "sp",     "end", "con",    "bevel",
      "c_interp", "d_interp", "lod",  "shadow_obj", "trace_obj", "ctech", "stech", "call",   "csh", "maplib", "usemap"};
  return std::find(std::begin(known), std::end(known), keyword) != std::end(known);
}

}  // namespace

void bad_ply(const std::string& what) { throw Error(ErrorKind::InvalidInput, "PLY: " + what); }

PlyHeader check_ply_header(Bytes bytes, const InputLimits& limits) {
  constexpr std::size_t kMaxHeader = 1 << 16;
  std::string_view text = as_text(bytes.first(std::min(bytes.size(), kMaxHeader)));
  if (next_line(text) != "ply") bad_ply("missing 'ply' magic line");

  std::vector<PlyElement> elements;
  bool ascii = false, big_endian = false, have_format = false, ended = false;
  while (!text.empty()) {
    const auto t = tokens(next_line(text));
    if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "end_header") {
      ended = true;
      break;
    }
    if (t[0] == "format") {
      if (t.size() != 3 || t[2] != "1.0") bad_ply("format line is not '<encoding> 1.0'");
      if (t[1] == "ascii")
        ascii = true;
      else if (t[1] == "binary_big_endian")
        big_endian = true;
      else if (t[1] != "binary_little_endian")
        bad_ply("unknown format '" + std::string(t[1]) + "'");
      have_format = true;
    } else if (t[0] == "element") {
      PlyElement e;
      if (t.size() != 3 || !parse_number(t[2], e.count)) bad_ply("malformed element line");
      e.name = t[1];
      // OpenMesh reads vertex and face elements; anything else is not a mesh we accept.
      if (e.name != "vertex" && e.name != "face")
        throw Error(ErrorKind::UnsupportedFormat, "PLY element '" + std::string(e.name) + "' is not supported");
      if (e.name == "face" && (elements.empty() || elements.back().name != "vertex"))
        bad_ply("the face element must follow the vertex element");
      elements.push_back(e);
    } else if (t[0] == "property") {
      if (elements.empty()) bad_ply("property before any element");
      PlyElement& e = elements.back();
      if (t.size() == 5 && t[1] == "list") {
        if (!ply_integral(t[2]) || ply_type_size(t[3]) == 0) bad_ply("invalid list types");
        const bool face_indices = e.name == "face" && (t[4] == "vertex_indices" || t[4] == "vertex_index");
        if (face_indices && !ply_integral(t[3])) bad_ply("face indices must be integers");
        e.properties.push_back({t[3], t[2], t[4], face_indices});
      } else if (t.size() == 3) {
        if (ply_type_size(t[1]) == 0) bad_ply("unknown property type '" + std::string(t[1]) + "'");
        e.properties.push_back({t[1], {}, t[2], false});
      } else {
        bad_ply("malformed property line");
      }
    } else {
      bad_ply("unexpected header line '" + std::string(t[0]) + "'");
    }
  }
  if (!ended) bad_ply("no end_header within the first 64 KiB");
  if (!have_format) bad_ply("no format line");
  if (elements.empty() || elements.front().name != "vertex") bad_ply("no vertex element first");
  const std::uint64_t vertices = elements.front().count;
  const std::uint64_t faces = elements.size() > 1 ? elements[1].count : 0;
  check_counts(vertices, faces, limits, "PLY");
  if (faces == 0) throw Error(ErrorKind::Unusable, "PLY file has no faces");
  if (std::none_of(elements[1].properties.begin(), elements[1].properties.end(),
                   [](const PlyProperty& p) { return p.face_indices; }))
    bad_ply("face element without a vertex_indices list");
  PlyHeader header;
  header.elements = std::move(elements);
  header.ascii = ascii;
  header.big_endian = big_endian;
  header.size = static_cast<std::size_t>(text.data() - reinterpret_cast<const char*>(bytes.data()));
  return header;
}

std::string check_ply(Bytes bytes, const InputLimits& limits) {
  const PlyHeader header = check_ply_header(bytes, limits);
  const auto& [elements, ascii, big_endian, header_size] = header;
  const std::uint64_t vertices = elements.front().count;
  const std::uint64_t triangles = walk_ply_body(bytes, header_size, elements, ascii, big_endian, vertices);
  check_counts(vertices, triangles, limits, "PLY");

  // OpenMesh's header parser spins on lines it cannot parse: it only ever sees a header
  // regenerated from what was validated here (comments and obj_info dropped).
  std::string out = std::string("ply\nformat ") +
                    (ascii        ? "ascii"
                     : big_endian ? "binary_big_endian"
                                  : "binary_little_endian") +
                    " 1.0\n";
  for (const PlyElement& e : elements) {
    out.append("element ").append(e.name).append(" ").append(std::to_string(e.count)).append("\n");
    for (const PlyProperty& p : e.properties) {
      out.append("property ");
      if (!p.count_type.empty()) out.append("list ").append(p.count_type).append(" ");
      out.append(p.type).append(" ").append(p.name).append("\n");
    }
  }
  out.append("end_header\n").append(as_text(bytes).substr(header_size));
  return out;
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
    for (std::size_t pos = text.find("endfacet"); pos != std::string_view::npos; pos = text.find("endfacet", pos + 8))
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
    throw Error(ErrorKind::InvalidInput, "STL input of " + std::to_string(bytes.size()) +
                                             " bytes is neither ascii ('solid') nor a binary STL (84-byte minimum)");
  std::uint32_t n = 0;
  std::memcpy(&n, bytes.data() + 80, 4);
  throw Error(ErrorKind::InvalidInput, "binary STL header claims " + std::to_string(n) + " triangles (" +
                                           std::to_string(84 + 50 * std::uint64_t{n}) + " bytes) but the input has " +
                                           std::to_string(bytes.size()) + " bytes");
}

Mesh read_obj(Bytes bytes, const InputLimits& limits) {
  std::string_view text = as_text(bytes);
  std::vector<double> xyz;
  std::vector<std::int32_t> corners;  // three per triangle
  std::vector<std::int32_t> polygon;
  std::vector<std::string_view> t;
  std::uint64_t vt = 0, vn = 0;
  std::size_t line_no = 0;
  while (!text.empty()) {
    const std::string_view line = next_line(text);
    ++line_no;
    tokens(line, t);
    if (t.empty()) continue;
    const std::uint64_t v = xyz.size() / 3;
    if (t[0] == "v") {
      double p[3];
      if (t.size() < 4 || !parse_number(t[1], p[0]) || !parse_number(t[2], p[1]) || !parse_number(t[3], p[2]))
        throw Error(ErrorKind::InvalidInput,
                    "OBJ line " + std::to_string(line_no) + ": a vertex needs three finite coordinates");
      xyz.insert(xyz.end(), p, p + 3);
    } else if (t[0] == "vt") {
      ++vt;
    } else if (t[0] == "vn") {
      ++vn;
    } else if (t[0] == "f") {
      if (t.size() < 4)
        throw Error(ErrorKind::InvalidInput,
                    "OBJ line " + std::to_string(line_no) + ": face with fewer than 3 vertices");
      polygon.clear();
      for (std::size_t k = 1; k < t.size(); ++k) {
        std::string_view corner = t[k];
        const std::uint64_t counts[3] = {v, vt, vn};
        for (int slot = 0; slot < 3 && !corner.empty(); ++slot) {
          const std::size_t slash = std::min(corner.find('/'), corner.size());
          const std::string_view index = corner.substr(0, slash);
          corner.remove_prefix(std::min(slash + 1, corner.size()));
          if (index.empty() && slot > 0) continue;  // "1//3"
          std::int64_t i = 0;
          if (!parse_number(index, i) || i == 0 || static_cast<std::uint64_t>(i < 0 ? -i : i) > counts[slot])
            throw Error(ErrorKind::InvalidInput, "OBJ line " + std::to_string(line_no) + ": face index '" +
                                                     std::string(t[k]) + "' refers to no defined element");
          // 1-based, or negative: counted back from the last vertex defined so far.
          if (slot == 0) polygon.push_back(static_cast<std::int32_t>(i > 0 ? i - 1 : static_cast<std::int64_t>(v) + i));
        }
      }
      for (std::size_t k = 1; k + 1 < polygon.size(); ++k)
        corners.insert(corners.end(), {polygon[0], polygon[k], polygon[k + 1]});
    } else if (t[0].front() != '#' && t[0] != "mtllib" && t[0] != "usemtl" && !is_obj_statement(t[0])) {
      throw Error(ErrorKind::InvalidInput,
                  "OBJ line " + std::to_string(line_no) + " is no OBJ statement (junk, or another format)");
    }
    check_counts(xyz.size() / 3, corners.size() / 3, limits, "OBJ");
  }
  if (corners.empty()) throw Error(ErrorKind::Unusable, "OBJ file has no faces");
  Mesh mesh;
  mesh.vertices = Eigen::Map<const Positions>(xyz.data(), static_cast<Eigen::Index>(xyz.size() / 3), 3);
  mesh.faces = Eigen::Map<const Triangles>(corners.data(), static_cast<Eigen::Index>(corners.size() / 3), 3);
  return mesh;
}

void check_off(Bytes bytes, const InputLimits& limits) {
  // Strict, line-based: plain "OFF", then "nv nf ne", nv lines "x y z", nf lines "k i1 .. ik".
  // OpenMesh's OFF reader loops on a failed stream as long as a face's count says, so nothing
  // else reaches it.
  std::string_view text = as_text(bytes);
  std::size_t line_no = 0;
  auto content_line = [&]() -> std::vector<std::string_view> {
    while (!text.empty()) {
      const std::string_view line = next_line(text);
      ++line_no;
      auto t = tokens(line.substr(0, line.find('#')));
      if (!t.empty()) return t;
    }
    return {};
  };
  auto bad = [&](const std::string& what) {
    throw Error(ErrorKind::InvalidInput, "OFF line " + std::to_string(line_no) + ": " + what);
  };
  std::vector<std::string_view> t = content_line();
  if (t.empty() || t[0].size() < 3 || t[0].substr(t[0].size() - 3) != "OFF")
    throw Error(ErrorKind::InvalidInput, "OFF header keyword missing");
  if (t.size() > 1 && t[1] == "BINARY") throw Error(ErrorKind::UnsupportedFormat, "binary OFF is not supported");
  if (t[0] != "OFF")
    throw Error(ErrorKind::UnsupportedFormat,
                "OFF variant '" + std::string(t[0]) + "' is not supported (plain OFF only)");
  t.erase(t.begin());
  if (t.empty()) t = content_line();
  std::uint64_t nv = 0, nf = 0, ne = 0;
  if (t.size() != 3 || !parse_number(t[0], nv) || !parse_number(t[1], nf) || !parse_number(t[2], ne))
    throw Error(ErrorKind::InvalidInput, "OFF header lacks the 'vertices faces edges' counts");
  check_counts(nv, nf, limits, "OFF");
  // Ascii minimum: "0 0 0\n" per vertex, "3 0 0 0\n" per face; refuses lying counts up front.
  check_payload(saturating_add(saturating_mul(nv, 6), saturating_mul(nf, 8)), text.size(), "OFF");
  if (nf == 0) throw Error(ErrorKind::Unusable, "OFF file has no faces");
  for (std::uint64_t v = 0; v < nv; ++v) {
    t = content_line();
    double x = 0;
    if (t.size() != 3 || !parse_number(t[0], x) || !parse_number(t[1], x) || !parse_number(t[2], x))
      bad("vertex " + std::to_string(v) + " is not 'x y z'");
  }
  std::uint64_t triangles = 0;
  for (std::uint64_t f = 0; f < nf; ++f) {
    t = content_line();
    std::uint64_t k = 0;
    if (t.empty() || !parse_number(t[0], k) || k < 3 || k > nv || t.size() != k + 1)
      bad("face " + std::to_string(f) + " is not 'k i1 .. ik' with 3 <= k <= " + std::to_string(nv));
    for (std::uint64_t c = 1; c <= k; ++c) {
      std::uint64_t index = 0;
      if (!parse_number(t[c], index) || index >= nv)
        bad("face " + std::to_string(f) + " has invalid vertex index '" + std::string(t[c]) + "'");
    }
    triangles += k - 2;
  }
  if (!content_line().empty()) bad("content follows the last face the header declares");
  check_counts(nv, triangles, limits, "OFF");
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
