// `medmesh info`: version and build facts, handy for bug reports.
#include <iostream>

#include "commands.hpp"

namespace {
const medmesh::cli::CommandRegistration info_command{
    "info", "Print version and build information",
    [](CLI::App&) { return [] { std::cout << "medmesh " << MEDMESH_VERSION << "\n"; }; }};
}  // namespace
