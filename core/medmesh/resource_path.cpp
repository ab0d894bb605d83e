#include "medmesh/resource_path.hpp"

namespace medmesh {

std::optional<std::filesystem::path> find_resource(const std::vector<std::filesystem::path>& beside_executable,
                                                   const std::vector<std::filesystem::path>& fallbacks,
                                                   const std::function<bool(const std::filesystem::path&)>& accept) {
  std::error_code ec;
  std::vector<std::filesystem::path> candidates;
  if (const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec); !ec)
    for (const auto& relative : beside_executable) candidates.push_back(exe.parent_path() / relative);
  candidates.insert(candidates.end(), fallbacks.begin(), fallbacks.end());
  for (const auto& c : candidates)
    if (accept(c)) return std::filesystem::weakly_canonical(c, ec);
  return std::nullopt;
}

}  // namespace medmesh
