#include "result_format.hpp"

#include <sstream>

#include "service.hpp"

namespace medmesh::server {
namespace {

std::string number_text(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

std::string direction_text(const Vec3& v) {
  std::ostringstream o;
  o.precision(6);
  o << v.x() << ',' << v.y() << ',' << v.z();
  return o.str();
}

}  // namespace

// Cache-Control: private, no-store comes with every /v1/ response (http_server.cpp); the ETag lets a
// client tell two results apart without comparing bodies.
StoredResult stored_result(const std::shared_ptr<const JobResult>& result) {
  const pipeline::OptimizeSummary& s = result->summary;
  const cascade::OptimizeReport& first = s.first();
  StoredResult out;
  out.body = std::shared_ptr<const std::string>(result, &result->body);
  out.content_type = result->content_type;
  const auto header = [&out](std::string name, std::string value) {
    out.headers.emplace_back(std::move(name), std::move(value));
  };
  header("X-Medmesh-Version", MEDMESH_VERSION);
  header("X-Medmesh-Model", s.model_name);
  header("X-Medmesh-Model-Checksum", s.model_checksum);
  header("X-Medmesh-Pipeline", cascade::to_string(s.pipeline));
  header("X-Medmesh-Slice-Prior", first.slice_prior ? "true" : "false");
  if (s.mesh_grid) header("X-Medmesh-Mesh-Grid", pipeline::to_string(*s.mesh_grid));
  header("X-Medmesh-Frame", to_string(s.frame));
  header("X-Medmesh-Faces", std::to_string(s.faces));
  header("X-Medmesh-Vertices", std::to_string(s.vertices));
  header("X-Medmesh-Volume-Before", number_text(s.volume_before));
  header("X-Medmesh-Volume-After", number_text(s.volume_after));
  header("X-Medmesh-Slice-Direction", direction_text(first.slice_direction));
  header("X-Medmesh-Slice-Direction-Estimated", first.slice_direction_estimated ? "true" : "false");
  if (s.labels_chosen) {
    std::string list;
    for (const auto& surface : s.surfaces) {
      if (!list.empty()) list += ',';
      list += std::to_string(surface.label);
    }
    header("X-Medmesh-Labels", list);
  }
  std::string timing;
  for (const auto& [stage, seconds] : result->stage_seconds)
    timing += stage + ";dur=" + number_text(seconds * 1000.0) + ", ";
  header("Server-Timing", timing + "work;dur=" + number_text(result->seconds * 1000.0));
  header("Content-Disposition", "attachment; filename=\"" + result->filename + "\"");
  header("ETag", etag(result->body));
  return out;
}

void write_result(HttpResponse& response, const StoredResult& result) {
  response.status = 200;
  response.body = *result.body;
  response.content_type = result.content_type;
  for (const auto& [name, value] : result.headers) response.set_header(name, value);
}

nlohmann::json result_stats(const JobResult& result) {
  const pipeline::OptimizeSummary& s = result.summary;
  const cascade::OptimizeReport& first = s.first();
  nlohmann::json surfaces = nlohmann::json::array();
  for (const auto& surface : s.surfaces)
    surfaces.push_back({{"label", surface.label},
                        {"faces", surface.report.faces},
                        {"volume_before", surface.report.volume_before},
                        {"volume_after", surface.report.volume_after}});
  nlohmann::json decimation = nullptr;
  if (s.decimation)
    decimation = {{"faces_before", s.decimation->faces_before},
                  {"faces_after", s.decimation->faces_after},
                  {"reached_target", s.decimation->reached_target},
                  {"max_error_mm", s.decimation->max_error_mm}};
  nlohmann::json timings = nlohmann::json::object();
  for (const auto& [stage, seconds] : result.stage_seconds) timings[stage] = seconds;
  return {{"pipeline", cascade::to_string(s.pipeline)},
          {"slice_prior", first.slice_prior},
          {"model", s.model_name},
          {"model_checksum", s.model_checksum},
          {"version", MEDMESH_VERSION},
          {"frame", to_string(s.frame)},
          {"faces", s.faces},
          {"vertices", s.vertices},
          {"volume_before", s.volume_before},
          {"volume_after", s.volume_after},
          {"slice_direction", {first.slice_direction.x(), first.slice_direction.y(), first.slice_direction.z()}},
          {"slice_direction_estimated", first.slice_direction_estimated},
          {"staircase_vertices", first.staircase_vertices},
          {"stages", first.stages.size()},
          {"decimation", decimation},
          {"mesh_grid", s.mesh_grid ? pipeline::to_json(*s.mesh_grid) : nlohmann::json(nullptr)},
          {"surfaces", surfaces},
          {"bytes", result.body.size()},
          {"seconds", result.seconds},
          {"stage_seconds", timings}};
}

}  // namespace medmesh::server
