# Every third-party dependency comes from a Debian 12 package (scripts/install-deps.sh).
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMesh CONFIG REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(CGAL CONFIG REQUIRED)
find_package(nanoflann CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenSSL REQUIRED)  # SHA-256 of model files
find_package(Threads REQUIRED)

# Debian's NIFTIConfig.cmake points at non-multiarch paths and fails; wrap the libraries ourselves.
find_path(NIFTI_INCLUDE_DIR nifti2_io.h PATH_SUFFIXES nifti REQUIRED)
find_library(NIFTI2_LIBRARY nifti2 REQUIRED)
find_library(ZNZ_LIBRARY znz REQUIRED)
add_library(medmesh_nifti INTERFACE)
target_include_directories(medmesh_nifti SYSTEM INTERFACE ${NIFTI_INCLUDE_DIR})
target_link_libraries(medmesh_nifti INTERFACE ${NIFTI2_LIBRARY} ${ZNZ_LIBRARY} ZLIB::ZLIB m)

# teem (NRRD): Debian ships the library in /usr/lib without a usable imported target.
find_path(TEEM_INCLUDE_DIR teem/nrrd.h REQUIRED)
find_library(TEEM_LIBRARY teem REQUIRED)
add_library(medmesh_teem INTERFACE)
target_include_directories(medmesh_teem SYSTEM INTERFACE ${TEEM_INCLUDE_DIR})
target_link_libraries(medmesh_teem INTERFACE ${TEEM_LIBRARY})
