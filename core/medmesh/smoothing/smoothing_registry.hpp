#pragma once
// Name-based access to every smoothing method (comparison filters, staircase-aware), for the CLI (`medmesh smooth
// --method NAME`), `medmesh mc --smooth`, the service and the quality benchmark.
#include <map>
#include <string>
#include <vector>

#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::smoothing {

// Overrides of a filter's parameters by name ("iterations", "lambda", "mu", "pass_band", ...);
// unknown names are an Error(InvalidArgument), out-of-range values too.
using FilterOverrides = std::map<std::string, double>;

struct FilterInfo {
  std::string name;                        // laplacian, laplacian-cot, taubin, hc, hc-cot, bilateral, ...
  std::string description;                 // one line, with the paper it follows
  std::map<std::string, double> defaults;  // every parameter it accepts, with its default
};

const std::vector<FilterInfo>& available_filters();

// Runs filter `name` on the mesh in place. Throws Error(InvalidArgument) for an unknown name.
void apply_filter(Mesh& mesh, const std::string& name, const FilterOverrides& overrides = {},
                  const Progress& progress = {});

}  // namespace medmesh::smoothing
