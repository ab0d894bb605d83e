// medmesh: command-line front end over core/. Exit code 0 on success, 1 with one clear line on
// stderr on any error, 2 for bad usage.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <thread>

#include "commands.hpp"
#include "medmesh/error.hpp"
#include "medmesh/huge_pages.hpp"
#include "medmesh/parallel.hpp"
#include "medmesh/parameter_text.hpp"

namespace medmesh::cli {

std::vector<CommandSpec>& command_registry() {
  static std::vector<CommandSpec> registry;
  return registry;
}

Vec3 parse_direction(const std::string& text) {
  if (const auto v = medmesh::parse_direction(text)) return *v;
  throw Error(ErrorKind::InvalidArgument,
              "--slice-direction must be x, y, z or three numbers X,Y,Z (not all zero), got '" + text + "'");
}

void print_progress(std::string_view stage, double fraction) {
  std::cerr << "\r[" << stage << "] " << std::lround(fraction * 100.0) << "%   " << (fraction >= 1.0 ? "\n" : "")
            << std::flush;
}

}  // namespace medmesh::cli

int main(int argc, char** argv) {
  using namespace medmesh::cli;
  medmesh::reexec_with_huge_page_malloc(argv);
  const auto parallelism = medmesh::parallelism_limit(std::max(1u, std::thread::hardware_concurrency()));
  CLI::App app{"medmesh: staircase-aware optimization of medical Marching Cubes meshes"};
  app.set_version_flag("--version", std::string(MEDMESH_VERSION));
  app.require_subcommand(1);
  auto& registry = command_registry();
  std::sort(registry.begin(), registry.end(),
            [](const CommandSpec& a, const CommandSpec& b) { return a.name < b.name; });
  std::vector<std::pair<CLI::App*, std::function<void()>>> actions;
  for (auto& spec : registry) {
    CLI::App* sub = app.add_subcommand(spec.name, spec.description);
    actions.emplace_back(sub, spec.setup(*sub));
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    for (auto& [sub, action] : actions)
      if (sub->parsed()) action();
  } catch (const medmesh::Error& e) {
    std::cerr << "medmesh: error: " << to_string(e.kind()) << ": " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "medmesh: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
