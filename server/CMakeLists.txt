# server/: medmeshd, the HTTP service over medmesh::runtime (docs/service.md, docs/architecture.md).
# cpp-httplib is Debian's split build: link it through pkg-config so every TU that sees httplib.h
# gets the same CPPHTTPLIB_* defines as the .so (docs/architecture.md, "Third-party libraries").
# Only http_server.cpp includes it, because <resolv.h> breaks Eigen headers that follow it.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# libyaml: the integration tests read proto/openapi.yaml to check responses against it.
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
# hiredis: the shared job store (--redis, docs/scaling.md).
pkg_check_modules(HIREDIS REQUIRED IMPORTED_TARGET hiredis)

# The OpenAPI contract is compiled into the binary so GET /openapi.yaml serves exactly the file
# CI lints; CMAKE_CONFIGURE_DEPENDS re-runs the embedding when the file changes.
set(MEDMESH_OPENAPI_FILE ${CMAKE_SOURCE_DIR}/proto/openapi.yaml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${MEDMESH_OPENAPI_FILE})
file(READ ${MEDMESH_OPENAPI_FILE} MEDMESH_OPENAPI_TEXT)
string(FIND "${MEDMESH_OPENAPI_TEXT}" ")openapi\"" MEDMESH_OPENAPI_DELIM)
if(NOT MEDMESH_OPENAPI_DELIM EQUAL -1)
  message(FATAL_ERROR "proto/openapi.yaml contains the raw-string delimiter )openapi\"")
endif()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/openapi_embedded.cpp CONTENT
  "// Generated from proto/openapi.yaml by server/CMakeLists.txt.\n#include \"openapi_spec.hpp\"\nnamespace medmesh::server {\nstd::string_view openapi_yaml() noexcept {\n  static constexpr char text[] = R\"openapi(@MEDMESH_OPENAPI_TEXT@)openapi\";\n  return {text, sizeof text - 1};\n}\n}  // namespace medmesh::server\n"
  @ONLY)

file(GLOB MEDMESH_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM MEDMESH_SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(medmesh_server_lib STATIC ${MEDMESH_SERVER_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/openapi_embedded.cpp)
target_include_directories(medmesh_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# Two unity batches instead of 18 translation units that each parsed Eigen, nlohmann-json and spdlog
# (~13 s apiece); http_server.cpp stays alone because of httplib.h's <resolv.h>.
set_target_properties(medmesh_server_lib PROPERTIES UNITY_BUILD ${MEDMESH_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 9)
set_source_files_properties(http_server.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
target_link_libraries(medmesh_server_lib PUBLIC medmesh::runtime CLI11::CLI11 nlohmann_json::nlohmann_json
  spdlog::spdlog TBB::tbb Threads::Threads PRIVATE PkgConfig::HTTPLIB PkgConfig::HIREDIS OpenSSL::Crypto)
# The viewer's files in the source tree: the last place default_web_root() looks.
target_compile_definitions(medmesh_server_lib PRIVATE MEDMESH_SOURCE_WEB_DIR="${CMAKE_SOURCE_DIR}/web")

add_executable(medmeshd main.cpp)
target_link_libraries(medmeshd PRIVATE medmesh_server_lib)
install(TARGETS medmeshd RUNTIME DESTINATION bin)
# The viewer page and the parts of three.js (from `npm ci --prefix web`, MIT licence included) that
# medmeshd serves under /vendor/three/; without node_modules GET / explains how to install it.
install(FILES ${CMAKE_SOURCE_DIR}/web/index.html ${CMAKE_SOURCE_DIR}/web/app.js ${CMAKE_SOURCE_DIR}/web/style.css
  DESTINATION share/medmesh/web)
if(EXISTS ${CMAKE_SOURCE_DIR}/web/node_modules/three/build/three.module.js)
  set(MEDMESH_THREE_DIR ${CMAKE_SOURCE_DIR}/web/node_modules/three)
  install(FILES ${MEDMESH_THREE_DIR}/LICENSE ${MEDMESH_THREE_DIR}/package.json
    DESTINATION share/medmesh/web/node_modules/three)
  install(DIRECTORY ${MEDMESH_THREE_DIR}/build DESTINATION share/medmesh/web/node_modules/three
    FILES_MATCHING PATTERN "three.module.js" PATTERN "three.core.js")
  install(DIRECTORY ${MEDMESH_THREE_DIR}/examples/jsm DESTINATION share/medmesh/web/node_modules/three/examples
    FILES_MATCHING PATTERN "*.js" PATTERN "*.wasm")
endif()

# What tests/server_*_test.cpp link (tests/CMakeLists.txt picks medmesh_<module>): the library,
# an httplib client, Draco to read label attributes, libyaml for the contract, and the two binaries
# they start.
add_library(medmesh_server INTERFACE)
target_link_libraries(medmesh_server INTERFACE medmesh_server_lib PkgConfig::HTTPLIB draco::draco PkgConfig::YAML
  OpenSSL::Crypto)
add_dependencies(medmesh_server medmeshd medmesh)
target_compile_definitions(medmesh_server INTERFACE
  MEDMESH_SERVER_PATH="$<TARGET_FILE:medmeshd>"
  MEDMESH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# The contract is linted like code (npm @redocly/cli); skipped with a message without node/npm.
# (enable_testing here too: the top level enables testing only after adding this directory.)
if(MEDMESH_BUILD_TESTS)
  enable_testing()
  add_test(NAME proto_openapi_lint COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lint_openapi.sh)
  set_tests_properties(proto_openapi_lint PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()

# medmeshd links the runtime only (core/CMakeLists.txt): no symbol of the trainer, CGAL or the
# phantom generator may reach it.
if(MEDMESH_BUILD_TESTS)
  add_test(NAME medmeshd_links_runtime_only
    COMMAND sh -c "! nm -C \"$1\" | grep -E 'CGAL::|medmesh::training::|medmesh::synth::|medmesh::metrics::'" sh
            $<TARGET_FILE:medmeshd>)
endif()
