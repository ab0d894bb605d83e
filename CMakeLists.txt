cmake_minimum_required(VERSION 3.25)
project(medmesh VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MEDMESH_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MEDMESH_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(MEDMESH_BUILD_SERVER "Build medmeshd (server/)" ON)
option(MEDMESH_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(MEDMESH_WERROR "Treat warnings as errors" OFF)
# Unity batches for core/, cli/ and server/ (docs/architecture.md, "Build"); scripts/tidy.sh turns
# them off so that its compile database lists every source file.
option(MEDMESH_UNITY_BUILD "Compile core, CLI and server sources in unity batches" ON)
set(MEDMESH_SANITIZE "" CACHE STRING "Sanitizers to enable, e.g. address,undefined")

add_compile_options(-Wall -Wextra)
if(MEDMESH_WERROR)
  add_compile_options(-Werror)
endif()
if(MEDMESH_SANITIZE)
  add_compile_options(-fsanitize=${MEDMESH_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${MEDMESH_SANITIZE})
  # GCC 12's -Wmaybe-uninitialized reports false positives inside libstdc++/OpenMesh/Eigen
  # templates once sanitizer instrumentation changes inlining; the Release build keeps it on.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
  # TBB's scheduler (libtbb.so) is not instrumented, so ThreadSanitizer cannot see a parallel loop's
  # join and reports every loop as a race; under TSan loops run on their calling thread, and the
  # reports left are about the project's own threads (HTTP, workers, job stores).
  if(MEDMESH_SANITIZE MATCHES "thread")
    add_compile_definitions(MEDMESH_TBB_SERIAL)
  endif()
endif()

include(cmake/Dependencies.cmake)

add_subdirectory(core)
add_subdirectory(cli)
if(MEDMESH_BUILD_SERVER AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(server)
endif()
if(MEDMESH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MEDMESH_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(MEDMESH_BUILD_BENCH)
  add_subdirectory(bench)
endif()
