# libFuzzer targets, clang only: CC=clang CXX=clang++ cmake -DMEDMESH_BUILD_FUZZERS=ON
# (add -DMEDMESH_SANITIZE=address,undefined to catch memory errors, not just crashes).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MEDMESH_BUILD_FUZZERS needs clang (libFuzzer): CC=clang CXX=clang++")
endif()

# Coverage instrumentation for the code under test; libFuzzer's main only in the fuzzers.
foreach(lib medmesh_base medmesh_topology medmesh_io)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()

add_executable(read_mesh_fuzzer read_mesh_fuzzer.cpp)
target_link_libraries(read_mesh_fuzzer PRIVATE medmesh_io)
target_compile_options(read_mesh_fuzzer PRIVATE -fsanitize=fuzzer)
target_link_options(read_mesh_fuzzer PRIVATE -fsanitize=fuzzer)
