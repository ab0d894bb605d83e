# One executable per test file. A file named <module>_<topic>_test.cpp links only medmesh_<module>
# (and what it depends on) plus the test oracles (synth phantoms, metrics), so a module builds and
# tests on its own; other names (system_*: end to end; server_*, cli_*: the built programs) link
# everything.
find_package(GTest REQUIRED)
include(GoogleTest)
add_library(medmesh_test_support STATIC test_support.cpp)
target_include_directories(medmesh_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(medmesh_test_support PUBLIC medmesh_base GTest::gtest)
target_compile_definitions(medmesh_test_support PUBLIC
  MEDMESH_SHARED_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data"
  MEDMESH_TEST_FIXTURES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fixtures"
  MEDMESH_CLI_PATH="$<TARGET_FILE:medmesh>")
# Test code is not hot (the libraries under test keep their own flags), so it compiles at -O1:
# -O3 cost 2.1x the compile time of -O1 on server_api_test.cpp for no test-time gain. Every test
# reuses one precompiled header (GoogleTest, Eigen, nlohmann-json, the common std headers) built
# here; GCC accepts it because each test has the same flags and at least this target's definitions.
target_compile_options(medmesh_test_support PUBLIC -O1)
target_precompile_headers(medmesh_test_support PRIVATE
  <gtest/gtest.h> <Eigen/Core> <Eigen/Geometry> <nlohmann/json.hpp>
  <algorithm> <chrono> <cmath> <cstdint> <filesystem> <fstream> <functional> <map> <memory>
  <optional> <random> <regex> <set> <sstream> <string> <thread> <vector>)

file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(source ${test_sources})
  get_filename_component(name ${source} NAME_WE)
  string(REGEX MATCH "^[a-z]+" module ${name})
  add_executable(${name} ${source})
  if(TARGET medmesh_${module})
    target_link_libraries(${name} PRIVATE medmesh_${module} medmesh_synth medmesh_metrics)
  else()
    target_link_libraries(${name} PRIVATE medmesh_core)
    add_dependencies(${name} medmesh)  # CLI tests run the built binary
  endif()
  target_link_libraries(${name} PRIVATE medmesh_test_support GTest::gtest_main)
  target_precompile_headers(${name} REUSE_FROM medmesh_test_support)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endforeach()

# DICOM SEG fixtures are written with DCMTK's dcmseg in the tests themselves.
find_package(DCMTK CONFIG REQUIRED)
target_link_libraries(volume_dicom_seg_test PRIVATE DCMTK::dcmseg)
target_link_libraries(server_dicom_seg_test PRIVATE DCMTK::dcmseg)
target_link_libraries(server_malformed_corpus_test PRIVATE DCMTK::dcmseg)

# The shipped model against its documented format (JSON Schema and checksum rule), checked by an
# implementation independent of the C++ reader (python3-jsonschema from Debian).
add_test(NAME model_file_matches_schema
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_model_schema.py
          ${CMAKE_SOURCE_DIR}/proto/cascade-model.schema.json ${CMAKE_SOURCE_DIR}/models/default.mmodel.json)
add_test(NAME slice_prior_model_matches_schema
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slice_prior_model_test.sh $<TARGET_FILE:medmesh> ${CMAKE_SOURCE_DIR})

# The PACS hook end to end: Orthanc on loopback with pacs/orthanc/medmesh_hook.py and a real medmeshd.
if(TARGET medmeshd)
  add_test(NAME pacs_orthanc_hook COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/pacs/orthanc_hook_test.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(pacs_orthanc_hook PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 400)
endif()

# The web viewer in Debian's chromium driven by playwright-core (tests/web/viewer_test.mjs): skipped
# with a message without chromium, node or `npm ci --prefix web`; screenshots land in this folder.
if(TARGET medmeshd)
  add_test(NAME web_viewer
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/web/run_viewer_test.sh $<TARGET_FILE:medmeshd> ${CMAKE_SOURCE_DIR}
            ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(web_viewer PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 420)
endif()

# Namespaces equal folders under core/medmesh/ (docs/architecture.md).
add_test(NAME core_namespaces_match_folders COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_namespaces.sh ${CMAKE_SOURCE_DIR})
