find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB MEDMESH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(medmesh_tests ${MEDMESH_TEST_SOURCES} test_support.cpp)
target_include_directories(medmesh_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(medmesh_tests PRIVATE medmesh::core GTest::gtest GTest::gtest_main)
# Tests that use ../shared/data skip when it is absent.
target_compile_definitions(medmesh_tests PRIVATE
  MEDMESH_SHARED_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data"
  MEDMESH_TEST_FIXTURES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fixtures"
  MEDMESH_CLI_PATH="$<TARGET_FILE:medmesh>")
add_dependencies(medmesh_tests medmesh)
gtest_discover_tests(medmesh_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
