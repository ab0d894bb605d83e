// `medmesh smooth IN OUT --method NAME`: runs one comparison filter of the registry
// (core/medmesh/smoothing/smoothing_registry.hpp) on a mesh file; `--list` prints methods and defaults.
#include <chrono>
#include <iostream>
#include <optional>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "medmesh/error.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/parameter_text.hpp"
#include "medmesh/smoothing/smoothing_registry.hpp"

namespace {

struct SmoothOptions {
  std::string input, output, method;
  std::optional<int> iterations;
  std::vector<std::string> params;
  bool list = false;
  bool json = false;
};

medmesh::smoothing::FilterOverrides parse_overrides(const SmoothOptions& o) {
  medmesh::smoothing::FilterOverrides overrides;
  for (const auto& text : o.params) {
    const auto eq = text.find('=');
    if (eq == std::string::npos || eq == 0)
      throw medmesh::Error(medmesh::ErrorKind::InvalidArgument, "--param expects key=value, got '" + text + "'");
    const std::string key = text.substr(0, eq), value = text.substr(eq + 1);
    const auto number = medmesh::parse_number(value);
    if (!number)
      throw medmesh::Error(medmesh::ErrorKind::InvalidArgument, "--param " + key + ": '" + value + "' is not a number");
    overrides[key] = *number;
  }
  if (o.iterations) overrides["iterations"] = *o.iterations;
  return overrides;
}

void list_filters(bool json) {
  const auto& filters = medmesh::smoothing::available_filters();
  if (json) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& f : filters)
      out.push_back({{"name", f.name}, {"description", f.description}, {"defaults", f.defaults}});
    std::cout << nlohmann::json{{"filters", out}}.dump() << "\n";
    return;
  }
  for (const auto& f : filters) {
    std::cout << f.name << "  " << f.description << "\n   ";
    for (const auto& [key, value] : f.defaults) std::cout << " " << key << "=" << value;
    std::cout << "\n";
  }
}

void run(const SmoothOptions& o) {
  if (o.list) return list_filters(o.json);
  if (o.input.empty() || o.output.empty() || o.method.empty())
    throw medmesh::Error(medmesh::ErrorKind::InvalidArgument, "smooth needs IN, OUT and --method (see --list)");
  const auto overrides = parse_overrides(o);
  medmesh::Mesh mesh = medmesh::io::read_mesh_file(o.input);
  const double volume_before = medmesh::signed_volume(mesh);
  const auto start = std::chrono::steady_clock::now();
  medmesh::smoothing::apply_filter(mesh, o.method, overrides,
                                   medmesh::Progress([](std::string_view stage, double fraction) {
                                     medmesh::cli::print_progress(stage, fraction);
                                     return true;
                                   }));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  medmesh::io::write_mesh_file(mesh, o.output);
  if (!o.json) return;
  nlohmann::json parameters;
  for (const auto& f : medmesh::smoothing::available_filters())
    if (f.name == o.method) parameters = f.defaults;
  for (const auto& [key, value] : overrides) parameters[key] = value;
  std::cout << nlohmann::json{{"method", o.method},
                              {"parameters", parameters},
                              {"input", o.input},
                              {"output", o.output},
                              {"vertices", mesh.num_vertices()},
                              {"faces", mesh.num_faces()},
                              {"volume_before", volume_before},
                              {"volume_after", medmesh::signed_volume(mesh)},
                              {"seconds", seconds}}
                   .dump()
            << "\n";
}

const medmesh::cli::CommandRegistration smooth_command{
    "smooth", "Smooth a mesh file with one comparison filter (--list shows them)", [](CLI::App& app) {
      auto options = std::make_shared<SmoothOptions>();
      app.add_option("IN", options->input, "input mesh (ply, obj, stl, off, drc)");
      app.add_option("OUT", options->output, "output mesh; format from the extension");
      app.add_option("--method,-m", options->method, "filter name, e.g. taubin");
      app.add_option("--iterations,-n", options->iterations, "sets the filter's iterations");
      app.add_option("--param,-p", options->params, "key=value override, repeatable");
      app.add_flag("--list", options->list, "print the methods with their defaults");
      app.add_flag("--json", options->json, "print one JSON object on stdout");
      return [options] { run(*options); };
    }};

}  // namespace
