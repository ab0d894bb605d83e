// Operations endpoints, answered on HTTP threads without touching the worker pool so they stay
// responsive while every worker is busy: /healthz, /readyz, /metrics, /openapi.yaml.
#include "openapi_spec.hpp"
#include "service.hpp"

namespace medmesh::server {

void register_ops_routes(Router& router, Service& service) {
  router.add({"GET", "/healthz",
              [](const HttpRequest&, HttpResponse& response) { response.body = R"({"status":"ok"})"; }, false,
              /*protected_by_token=*/false});

  router.add({"GET", "/readyz",
              [&service](const HttpRequest&, HttpResponse& response) {
                nlohmann::json reasons = nlohmann::json::array();
                if (service.draining) reasons.push_back("shutting down");
                if (service.models.size() == 0) reasons.push_back("no model loaded");
                if (service.saturated()) reasons.push_back("work queue full");
                if (const auto why = service.jobs->unavailable_reason()) reasons.push_back(*why);
                response.status = reasons.empty() ? 200 : 503;
                response.body = nlohmann::json{{"status", reasons.empty() ? "ready" : "not ready"},
                                               {"reasons", reasons},
                                               {"queue_depth", service.pool.queue_depth()},
                                               {"queue_capacity", service.pool.queue_capacity()},
                                               {"workers_busy", service.pool.busy()},
                                               {"models", service.models.size()},
                                               {"job_store", service.jobs->name()}}
                                    .dump();
              },
              false, false});

  router.add({"GET", "/metrics",
              [&service](const HttpRequest&, HttpResponse& response) {
                service.refresh_gauges();
                response.content_type = "text/plain; version=0.0.4; charset=utf-8";
                response.body = service.metrics.render();
              },
              false, false});

  router.add({"GET", "/openapi.yaml",
              [](const HttpRequest&, HttpResponse& response) {
                response.content_type = "application/yaml";
                response.body = std::string(openapi_yaml());
              },
              false, false});
}

}  // namespace medmesh::server
