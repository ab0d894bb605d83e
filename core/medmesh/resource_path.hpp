#pragma once
// Where a shipped resource (the default model, the web viewer) lives: after `cmake --install`
// beside the executable under ../share/medmesh, in a build tree two or three levels below the
// sources, or at the source path baked in at configure time.
#include <filesystem>
#include <functional>
#include <optional>
#include <vector>

namespace medmesh {

// The first candidate that `accept`s, canonical: each of `beside_executable` taken relative to the
// running executable's folder (/proc/self/exe), then each of `fallbacks` as given.
std::optional<std::filesystem::path> find_resource(const std::vector<std::filesystem::path>& beside_executable,
                                                   const std::vector<std::filesystem::path>& fallbacks,
                                                   const std::function<bool(const std::filesystem::path&)>& accept);

}  // namespace medmesh
