#include "optimize_summary.hpp"

#include <cstdio>

namespace medmesh::cli {
namespace {

struct Totals {
  std::size_t staircase_vertices = 0;
  double surface_seconds = 0, detection_seconds = 0, optimize_seconds = 0;
};

Totals totals(const pipeline::OptimizeSummary& summary) {
  Totals t;
  for (const auto& surface : summary.surfaces) {
    t.staircase_vertices += surface.report.staircase_vertices;
    t.surface_seconds += surface.report.surface_seconds;
    t.detection_seconds += surface.report.detection_seconds;
    t.optimize_seconds += surface.report.seconds;
  }
  return t;
}

}  // namespace

nlohmann::json optimize_summary_json(const pipeline::OptimizeSummary& s) {
  const cascade::OptimizeReport& first = s.first();
  const Totals t = totals(s);
  nlohmann::json stages = nlohmann::json::array();
  for (const auto& stage : first.stages)
    stages.push_back(
        {{"seconds", stage.seconds}, {"volume_after", stage.volume_after}, {"flips_prevented", stage.flips_prevented}});
  nlohmann::json segments = nullptr;
  if (s.labels_chosen && s.surfaces.size() > 1) {
    segments = nlohmann::json::array();
    for (const auto& surface : s.surfaces)
      segments.push_back({{"label", surface.label},
                          {"faces", surface.report.faces},
                          {"volume_before", surface.report.volume_before},
                          {"volume_after", surface.report.volume_after}});
  }
  const Vec3& d = first.slice_direction;
  return {{"pipeline", cascade::to_string(s.pipeline)},
          {"slice_prior", first.slice_prior},
          {"model", s.model_name},
          {"model_checksum", s.model_checksum},
          {"vertices", s.vertices},
          {"faces", s.faces},
          {"volume_before", s.volume_before},
          {"volume_after", s.volume_after},
          {"slice_direction", {d[0] + 0.0, d[1] + 0.0, d[2] + 0.0}},
          {"slice_direction_estimated", first.slice_direction_estimated},
          {"staircase_vertices", t.staircase_vertices},
          {"surface_seconds", t.surface_seconds},
          {"detection_seconds", t.detection_seconds},
          {"stages", stages},
          {"segments", segments},
          {"mesh_grid", s.mesh_grid ? pipeline::to_json(*s.mesh_grid) : nlohmann::json(nullptr)},
          {"optimize_seconds", t.optimize_seconds}};
}

void print_optimize_summary(const std::string& output, const pipeline::OptimizeSummary& s, double total_seconds) {
  const cascade::OptimizeReport& first = s.first();
  const Totals t = totals(s);
  const double change = s.volume_before != 0.0 ? 100.0 * (s.volume_after / s.volume_before - 1.0) : 0.0;
  std::fprintf(
      stderr, "%s: %zu faces, volume %+.2f %%, slice direction (%.3f, %.3f, %.3f)%s, pipeline %s%s, model %s\n",
      output.c_str(), s.faces, change, first.slice_direction[0], first.slice_direction[1], first.slice_direction[2],
      first.slice_direction_estimated ? " estimated" : "", cascade::to_string(s.pipeline),
      first.slice_prior ? " with the learned slice prior" : "", s.model_name.c_str());
  if (s.mesh_grid) std::fprintf(stderr, "  Marching Cubes grid %s\n", pipeline::to_string(*s.mesh_grid).c_str());
  std::fprintf(stderr, "  surface %.2f s, detection %.2f s", t.surface_seconds, t.detection_seconds);
  for (std::size_t i = 0; i < first.stages.size(); ++i)
    std::fprintf(stderr, ", stage %zu %.2f s", i + 1, first.stages[i].seconds);
  std::fprintf(stderr, ", total %.2f s\n", total_seconds);
}

}  // namespace medmesh::cli
