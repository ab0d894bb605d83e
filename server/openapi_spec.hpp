#pragma once
// proto/openapi.yaml, embedded at build time (server/CMakeLists.txt) and served by GET /openapi.yaml.
#include <string_view>

namespace medmesh::server {

std::string_view openapi_yaml() noexcept;

}  // namespace medmesh::server
