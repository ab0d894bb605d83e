# cli/: the `medmesh` command. Each cmd_*.cpp registers one subcommand (see commands.hpp).
file(GLOB MEDMESH_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(medmesh ${MEDMESH_CLI_SOURCES})
# Header-only CLI11 was compiled once per subcommand file (~30 s each at -O3, 354 s of the build);
# two unity batches compile it twice and keep both cores busy.
set_target_properties(medmesh PROPERTIES UNITY_BUILD ${MEDMESH_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 7)
target_link_libraries(medmesh PRIVATE medmesh::core CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS medmesh RUNTIME DESTINATION bin)
# The shipped default model, found by cascade::default_model_path() after `cmake --install`.
install(FILES ${CMAKE_SOURCE_DIR}/models/default.mmodel.json DESTINATION share/medmesh/models OPTIONAL)
