# core/: the medmesh library, one static library per module so that each builds and tests alone.
# No HTTP here; server/ and cli/ are thin layers over medmesh::core.
set(MEDMESH_CORE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

# medmesh_module(NAME DIR deps...): every .cpp below medmesh/DIR (non-recursive).
function(medmesh_module name dir)
  file(GLOB sources CONFIGURE_DEPENDS ${MEDMESH_CORE_DIR}/medmesh/${dir}/*.cpp)
  if(NOT sources)  # a module still being written: headers only
    add_library(medmesh_${name} INTERFACE)
    target_include_directories(medmesh_${name} INTERFACE ${MEDMESH_CORE_DIR})
    string(REGEX REPLACE "PUBLIC|PRIVATE" "INTERFACE" deps "${ARGN}")
    target_link_libraries(medmesh_${name} ${deps})
    return()
  endif()
  add_library(medmesh_${name} STATIC ${sources})
  target_include_directories(medmesh_${name} PUBLIC ${MEDMESH_CORE_DIR})
  target_link_libraries(medmesh_${name} ${ARGN})
  # Unity batches of up to 6 files: Eigen, OpenMesh and CGAL headers are parsed and their templates
  # instantiated once per batch instead of once per file.
  set_target_properties(medmesh_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON UNITY_BUILD ${MEDMESH_UNITY_BUILD}
    UNITY_BUILD_BATCH_SIZE 6)
endfunction()

medmesh_module(base "." PUBLIC Eigen3::Eigen TBB::tbb nlohmann_json::nlohmann_json Threads::Threads PRIVATE OpenSSL::Crypto)
target_compile_definitions(medmesh_base PUBLIC MEDMESH_VERSION="${PROJECT_VERSION}")
medmesh_module(topology topology PUBLIC medmesh_base PRIVATE OpenMeshCore OpenMeshTools)  # decimate.cpp
medmesh_module(io io PUBLIC medmesh_topology PRIVATE OpenMeshCore draco::draco)
# DICOM SEG through DCMTK's dcmseg (brings dcmfg, dcmiod, dcmdata, oflog, ofstd).
find_package(DCMTK CONFIG REQUIRED)
medmesh_module(volume volume PUBLIC medmesh_base medmesh_regression PRIVATE medmesh_nifti medmesh_teem ZLIB::ZLIB DCMTK::dcmseg)
medmesh_module(filters filters PUBLIC medmesh_topology)
medmesh_module(metrics metrics PUBLIC medmesh_topology medmesh_volume PRIVATE CGAL::CGAL nanoflann::nanoflann)
medmesh_module(synth synth PUBLIC medmesh_volume medmesh_io medmesh_filters)
medmesh_module(staircase staircase PUBLIC medmesh_filters PRIVATE nanoflann::nanoflann)
# Name-based access to every smoothing method (comparison filters and staircase-aware ones).
medmesh_module(smoothing smoothing PUBLIC medmesh_filters medmesh_staircase)
# Slice-aware reconstruction of thick-slice masks: interpolation, smoothing, consistency clamp.
medmesh_module(reconstruction reconstruction PUBLIC medmesh_volume medmesh_filters)
# k-means + RBF networks + L-BFGS training (LBFGS++ is header-only, in /usr/include).
medmesh_module(regression regression PUBLIC medmesh_base)
# The learned cascade at run time: uFND, model files, optimisation.
medmesh_module(cascade cascade PUBLIC medmesh_staircase medmesh_regression medmesh_volume medmesh_reconstruction
  medmesh_io PRIVATE OpenSSL::Crypto)
target_compile_definitions(medmesh_cascade PRIVATE MEDMESH_SOURCE_MODELS_DIR="${CMAKE_SOURCE_DIR}/models")
# The optimisation use case the CLI, the service and the benches share (decoded input → outcome).
medmesh_module(pipeline pipeline PUBLIC medmesh_cascade medmesh_io medmesh_volume medmesh_topology)
# Offline cascade training (reference pairs through CGAL's AABB tree): the CLI's `train`, never the service.
medmesh_module(training training PUBLIC medmesh_cascade medmesh_metrics medmesh_io medmesh_topology)

# What the service runs: no trainer, no metrics (CGAL), no phantom generator.
add_library(medmesh_runtime INTERFACE)
add_library(medmesh::runtime ALIAS medmesh_runtime)
target_link_libraries(medmesh_runtime INTERFACE medmesh_base medmesh_topology medmesh_io medmesh_volume
  medmesh_reconstruction medmesh_filters medmesh_staircase medmesh_smoothing medmesh_regression medmesh_cascade
  medmesh_pipeline)
# Everything, for the CLI, the tests and the benches.
add_library(medmesh_core INTERFACE)
add_library(medmesh::core ALIAS medmesh_core)
target_link_libraries(medmesh_core INTERFACE medmesh_runtime medmesh_metrics medmesh_synth medmesh_training)
