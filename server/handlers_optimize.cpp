// POST /v1/optimize: synchronous. The HTTP thread validates and queues, then waits for the worker
// until the request's deadline; past it the job is cancelled (it stops at its next stage report)
// and the client gets 504.
#include "problem.hpp"
#include "result_format.hpp"
#include "service.hpp"

namespace medmesh::server {

void register_optimize_routes(Router& router, Service& service) {
  router.add({"POST", "/v1/optimize",
              [&service](const HttpRequest& request, HttpResponse& response) {
                const std::shared_ptr<Job> job = make_optimize_job(request, service, random_id());
                admit(service, job);
                if (!job->wait_until(job->deadline())) {
                  job->cancel();
                  write_problem(
                      response,
                      make_problem(504, "the request did not finish within its deadline of " +
                                            std::to_string(service.config.deadline_s) + " s; its work was cancelled"),
                      request.request_id, request.path);
                  return;
                }
                const Job::Snapshot s = job->snapshot();
                if (s.state == JobState::Succeeded)
                  write_result(response, stored_result(job->result()));
                else
                  write_problem(response, *s.error, request.request_id, request.path);
              },
              /*reads_body=*/true});
}

}  // namespace medmesh::server
