// Asynchronous jobs: POST /v1/jobs → 202 + Location; GET /v1/jobs/{id} (state, progress, stats,
// error); GET /v1/jobs/{id}/result; DELETE /v1/jobs/{id} (cancel, or forget a finished job).
#include "problem.hpp"
#include "result_format.hpp"
#include "service.hpp"

namespace medmesh::server {
namespace {

nlohmann::json job_json(const Job& job, const Service& service) {
  const Job::Snapshot s = job.snapshot();
  nlohmann::json j;
  j["id"] = job.id();
  j["state"] = to_string(s.state);
  j["progress"] = {{"stage", s.stage}, {"fraction", s.fraction}};
  j["cancel_requested"] = s.cancel_requested;
  j["age_s"] = s.age_s;
  j["stats"] = s.result ? result_stats(*s.result) : nlohmann::json::object();
  j["error"] = s.error ? problem_json(*s.error, job.request_id(), "/v1/jobs/" + job.id()) : nlohmann::json(nullptr);
  j["expires_in_s"] = s.finished_age_s ? nlohmann::json(std::max(0.0, service.config.job_ttl_s - *s.finished_age_s))
                                       : nlohmann::json(nullptr);
  j["links"] = {{"self", "/v1/jobs/" + job.id()}, {"result", "/v1/jobs/" + job.id() + "/result"}};
  return j;
}

void write_json(HttpResponse& response, int status, const nlohmann::json& j) {
  response.status = status;
  response.content_type = "application/json";
  response.body = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::shared_ptr<Job> find_or_404(Service& service, const HttpRequest& request, HttpResponse& response) {
  std::shared_ptr<Job> job = service.jobs.get(request.path_params.at(0));
  if (!job)
    write_problem(response, make_problem(404, "no job with this id (it never existed or has expired)"),
                  request.request_id, request.path);
  return job;
}

}  // namespace

void register_job_routes(Router& router, Service& service) {
  router.add({"POST", "/v1/jobs",
              [&service](const HttpRequest& request, HttpResponse& response) {
                std::shared_ptr<Job> job = make_optimize_job(request, service, random_id());
                if (!admit(service, job, request, response)) return;
                service.jobs.add(job);
                response.set_header("Location", "/v1/jobs/" + job->id());
                write_json(response, 202, job_json(*job, service));
              },
              /*reads_body=*/true});

  router.add({"GET", "/v1/jobs/{id}", [&service](const HttpRequest& request, HttpResponse& response) {
                if (const auto job = find_or_404(service, request, response))
                  write_json(response, 200, job_json(*job, service));
              }});

  router.add({"GET", "/v1/jobs/{id}/result", [&service](const HttpRequest& request, HttpResponse& response) {
                const auto job = find_or_404(service, request, response);
                if (!job) return;
                const Job::Snapshot s = job->snapshot();
                if (s.state == JobState::Succeeded) return write_result(response, *job->result());
                if (s.error) return write_problem(response, *s.error, request.request_id, request.path);
                Problem p = make_problem(409, std::string("the job is ") + to_string(s.state) + "; poll /v1/jobs/" +
                                                  job->id() + " until its state is succeeded");
                p.retry_after_s = 1;
                write_problem(response, p, request.request_id, request.path);
              }});

  router.add({"DELETE", "/v1/jobs/{id}", [&service](const HttpRequest& request, HttpResponse& response) {
                const auto job = find_or_404(service, request, response);
                if (!job) return;
                if (job->finished()) {
                  service.jobs.remove(job->id());
                  response.status = 204;
                  response.content_type.clear();
                  return;
                }
                job->cancel();
                write_json(response, 202, job_json(*job, service));
              }});
}

}  // namespace medmesh::server
