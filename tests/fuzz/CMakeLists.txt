# libFuzzer targets, clang only: CC=clang CXX=clang++ cmake -DMEDMESH_BUILD_FUZZERS=ON
# (add -DMEDMESH_SANITIZE=address,undefined to catch memory errors, not just crashes).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MEDMESH_BUILD_FUZZERS needs clang (libFuzzer): CC=clang CXX=clang++")
endif()

# Coverage instrumentation for the code under test; libFuzzer's main only in the fuzzers.
foreach(lib medmesh_base medmesh_topology medmesh_io medmesh_volume medmesh_regression medmesh_cascade)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()
if(TARGET medmesh_server_lib)
  target_compile_options(medmesh_server_lib PRIVATE -fsanitize=fuzzer-no-link)
endif()

# One executable per untrusted parser: mesh files, mask volumes, model files, the request layer.
function(medmesh_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()
medmesh_fuzzer(read_mesh_fuzzer medmesh_io)
medmesh_fuzzer(read_volume_fuzzer medmesh_volume)
medmesh_fuzzer(model_file_fuzzer medmesh_cascade)
if(TARGET medmesh_server_lib)
  medmesh_fuzzer(optimize_request_fuzzer medmesh_server_lib)
endif()
