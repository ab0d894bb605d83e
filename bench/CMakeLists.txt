find_package(benchmark REQUIRED)
file(GLOB MEDMESH_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
# The benchmarks share the test suite's analytic meshes (tests/test_support.hpp).
add_executable(medmesh_bench ${MEDMESH_BENCH_SOURCES} bench_main.cpp ${CMAKE_SOURCE_DIR}/tests/test_support.cpp)
target_include_directories(medmesh_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(medmesh_bench PRIVATE MEDMESH_SHARED_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data")
target_link_libraries(medmesh_bench PRIVATE medmesh::core benchmark::benchmark)
