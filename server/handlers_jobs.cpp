// Asynchronous jobs: POST /v1/jobs → 202 + Location; GET /v1/jobs/{id} (state, progress, stats,
// error); GET /v1/jobs/{id}/result; DELETE /v1/jobs/{id} (cancel, or forget a finished job).
// The store behind them is the service's JobBackend: this process, or Redis shared by replicas.
#include "idempotency.hpp"
#include "problem.hpp"
#include "result_format.hpp"
#include "service.hpp"

namespace medmesh::server {
namespace {

nlohmann::json job_json(const JobStatus& s) {
  nlohmann::json j;
  j["id"] = s.id;
  j["state"] = to_string(s.state);
  j["progress"] = {{"stage", s.stage}, {"fraction", s.fraction}};
  j["cancel_requested"] = s.cancel_requested;
  j["attempts"] = s.attempts;
  j["age_s"] = s.age_s;
  j["stats"] = s.stats;
  j["error"] = s.error ? problem_json(*s.error, s.request_id, "/v1/jobs/" + s.id) : nlohmann::json(nullptr);
  j["expires_in_s"] = s.expires_in_s ? nlohmann::json(*s.expires_in_s) : nlohmann::json(nullptr);
  j["links"] = {{"self", "/v1/jobs/" + s.id}, {"result", "/v1/jobs/" + s.id + "/result"}};
  return j;
}

void write_json(HttpResponse& response, int status, const nlohmann::json& j) {
  response.status = status;
  response.content_type = "application/json";
  response.body = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

void write_not_found(HttpResponse& response, const HttpRequest& request) {
  write_problem(response, make_problem(404, "no job with this id (it never existed or has expired)"),
                request.request_id, request.path);
}

}  // namespace

void register_job_routes(Router& router, Service& service) {
  router.add({"POST", "/v1/jobs",
              [&service](const HttpRequest& request, HttpResponse& response) {
                const auto key = idempotency_key(request);
                const JobBackend::Submission submitted = service.jobs->submit(request, key);
                response.set_header("Location", "/v1/jobs/" + submitted.job.id);
                if (submitted.replayed) response.set_header("Idempotent-Replayed", "true");
                write_json(response, 202, job_json(submitted.job));
              },
              /*reads_body=*/true});

  router.add({"GET", "/v1/jobs/{id}", [&service](const HttpRequest& request, HttpResponse& response) {
                if (const auto job = service.jobs->status(request.path_params.at(0)))
                  return write_json(response, 200, job_json(*job));
                write_not_found(response, request);
              }});

  router.add({"GET", "/v1/jobs/{id}/result", [&service](const HttpRequest& request, HttpResponse& response) {
                const std::string& id = request.path_params.at(0);
                const auto job = service.jobs->status(id);
                if (!job) return write_not_found(response, request);
                if (job->state == JobState::Succeeded) {
                  if (const auto result = service.jobs->result(id)) return write_result(response, *result);
                  return write_not_found(response, request);  // forgotten between the two reads
                }
                if (job->error) return write_problem(response, *job->error, request.request_id, request.path);
                Problem p = make_problem(409, std::string("the job is ") + to_string(job->state) + "; poll /v1/jobs/" +
                                                  id + " until its state is succeeded");
                p.retry_after_s = 1;
                write_problem(response, p, request.request_id, request.path);
              }});

  router.add({"DELETE", "/v1/jobs/{id}", [&service](const HttpRequest& request, HttpResponse& response) {
                const auto removal = service.jobs->cancel_or_forget(request.path_params.at(0));
                if (!removal) return write_not_found(response, request);
                if (removal->forgotten) {
                  response.status = 204;
                  response.content_type.clear();
                  return;
                }
                write_json(response, 202, job_json(removal->status));
              }});
}

}  // namespace medmesh::server
