find_package(benchmark REQUIRED)
file(GLOB MEDMESH_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
add_executable(medmesh_bench ${MEDMESH_BENCH_SOURCES})
target_link_libraries(medmesh_bench PRIVATE medmesh::core benchmark::benchmark benchmark::benchmark_main)
