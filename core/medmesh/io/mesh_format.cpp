// Format names, extensions and sniffing from magic bytes (PLY/Draco magic, the binary STL size
// rule 84 + 50 n, ascii keywords). Sniffing never trusts a "solid" prefix over the size rule.
#include <algorithm>
#include <cctype>
#include <cstring>
#include <string_view>

#include "medmesh/io/mesh_io.hpp"

namespace medmesh::io {

const char* to_string(MeshFormat format) noexcept {
  switch (format) {
    case MeshFormat::Ply: return "ply";
    case MeshFormat::Obj: return "obj";
    case MeshFormat::Stl: return "stl";
    case MeshFormat::Off: return "off";
    case MeshFormat::Draco: return "drc";
  }
  return "unknown";
}

std::optional<MeshFormat> mesh_format_from_name(const std::string& name_or_extension) {
  std::string s = name_or_extension;
  if (!s.empty() && s.front() == '.') s.erase(0, 1);
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  if (s == "ply") return MeshFormat::Ply;
  if (s == "obj") return MeshFormat::Obj;
  if (s == "stl") return MeshFormat::Stl;
  if (s == "off") return MeshFormat::Off;
  if (s == "drc" || s == "draco") return MeshFormat::Draco;
  return std::nullopt;
}

std::optional<MeshFormat> mesh_format_from_path(const std::filesystem::path& path) {
  return mesh_format_from_name(path.extension().string());
}

namespace {

bool starts_with(std::string_view text, std::string_view prefix) { return text.substr(0, prefix.size()) == prefix; }

// First line that is neither blank nor a '#' comment, without leading blanks.
std::string_view first_content_line(std::string_view text) {
  while (!text.empty()) {
    const std::size_t end = std::min(text.find('\n'), text.size());
    std::string_view line = text.substr(0, end);
    text.remove_prefix(std::min(end + 1, text.size()));
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string_view::npos || line[first] == '#') continue;
    return line.substr(first);
  }
  return {};
}

}  // namespace

std::optional<MeshFormat> sniff_mesh_format(std::span<const std::uint8_t> bytes) {
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), std::min<std::size_t>(bytes.size(), 4096));
  if (starts_with(text, "DRACO")) return MeshFormat::Draco;
  if (starts_with(text, "ply\n") || starts_with(text, "ply\r\n")) return MeshFormat::Ply;
  if (bytes.size() >= 84) {
    std::uint32_t n = 0;
    std::memcpy(&n, bytes.data() + 80, 4);  // little-endian host (x86-64/aarch64)
    if (bytes.size() == 84 + 50 * std::uint64_t{n}) return MeshFormat::Stl;
  }
  const std::string_view line = first_content_line(text);
  if (starts_with(line, "solid")) return MeshFormat::Stl;
  const std::string_view keyword = line.substr(0, line.find_first_of(" \t\r"));
  if (keyword.size() >= 3 && keyword.substr(keyword.size() - 3) == "OFF" &&
      keyword.find_first_not_of("STCN4nOFF") == std::string_view::npos)
    return MeshFormat::Off;
  for (std::string_view k : {"v", "vt", "vn", "vp", "f", "o", "g", "s", "mtllib", "usemtl"})
    if (keyword == k) return MeshFormat::Obj;
  return std::nullopt;
}

}  // namespace medmesh::io
