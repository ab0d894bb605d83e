# core/: the medmesh library. No HTTP here; server/ and cli/ are thin layers over it.
file(GLOB_RECURSE MEDMESH_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/medmesh/*.cpp)
add_library(medmesh_core STATIC ${MEDMESH_CORE_SOURCES})
add_library(medmesh::core ALIAS medmesh_core)
target_include_directories(medmesh_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(medmesh_core PUBLIC MEDMESH_VERSION="${PROJECT_VERSION}"
  CGAL_DISABLE_GMP=1)
target_link_libraries(medmesh_core
  PUBLIC Eigen3::Eigen TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE OpenMeshCore draco::draco CGAL::CGAL nanoflann::nanoflann
          medmesh_nifti medmesh_teem ZLIB::ZLIB Threads::Threads)
