#pragma once
// Subcommand registry of the `medmesh` CLI: each cmd_*.cpp adds itself with a static
// CommandRegistration, so commands stay independent files over core/.
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "medmesh/mesh.hpp"

namespace medmesh::cli {

// Called once to declare the subcommand's flags; returns the action to run when it is chosen.
using CommandSetup = std::function<std::function<void()>(CLI::App& subcommand)>;

struct CommandSpec {
  std::string name;
  std::string description;
  CommandSetup setup;
};

std::vector<CommandSpec>& command_registry();

struct CommandRegistration {
  CommandRegistration(std::string name, std::string description, CommandSetup setup) {
    command_registry().push_back({std::move(name), std::move(description), std::move(setup)});
  }
};

// A --slice-direction value: "x" | "y" | "z" (world axes) or "X,Y,Z", normalised; throws
// Error(InvalidArgument) otherwise ("auto" is the caller's to handle).
Vec3 parse_direction(const std::string& text);

// Progress on stderr so that --json output on stdout stays clean.
void print_progress(std::string_view stage, double fraction);

}  // namespace medmesh::cli
