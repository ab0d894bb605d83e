// GET /v1/models: the loaded models with their cards, the default model and request defaults.
#include "medmesh/cascade/optimize.hpp"
#include "service.hpp"

namespace medmesh::server {

void register_model_routes(Router& router, Service& service) {
  router.add({"GET", "/v1/models", [&service](const HttpRequest&, HttpResponse& response) {
                nlohmann::json j;
                j["default"] = service.models.default_name();
                j["models"] = service.models.describe();
                j["defaults"] = {{"format", "drc"},
                                 {"quantization", 16},
                                 {"frame", "input"},
                                 {"slice_direction", "auto"},
                                 {"decimate_error", 0.1},
                                 {"stages", "all"},
                                 // Which path each input takes unless pipeline= says otherwise.
                                 {"pipeline",
                                  {{"mask", cascade::to_string(cascade::OptimizeParams{}.mask_pipeline)},
                                   {"marching_cubes_mesh", cascade::to_string(cascade::OptimizeParams{}.mask_pipeline)},
                                   {"mesh", "cascade"}}}};
                j["limits"] = {{"max_body_bytes", service.config.max_body_bytes()},
                               {"max_faces", service.config.max_faces},
                               {"max_voxels", service.config.max_voxels},
                               {"deadline_s", service.config.deadline_s},
                               {"job_ttl_s", service.config.job_ttl_s}};
                response.body = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
              }});
}

}  // namespace medmesh::server
