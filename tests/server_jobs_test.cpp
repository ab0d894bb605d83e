// The asynchronous job API over loopback: 202 + Location, progress while running, the result
// equal to the synchronous answer, cancel of running and queued jobs, failures, expiry, ids.
#include "server_support.hpp"

namespace medmesh::test {
namespace {

// ~60k faces: long enough (about a second on one thread) to be seen running and cancelled.
const std::string& big_input() {
  static const std::string ply = as_string(io::write_mesh(staircase_sphere(45.0), io::MeshFormat::Ply));
  return ply;
}

class ServerJobs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto dir = temp_dir() / "jobs-models";
    write_tiny_model(dir);
    server_ = new Medmeshd(
        {"--models", dir.string(), "--workers", "1", "--threads-per-job", "1", "--queue", "4", "--job-ttl-s", "2"});
    contract_ = new Contract();
  }
  static void TearDownTestSuite() {
    delete server_;
    delete contract_;
  }
  static httplib::Result submit(const std::string& body, const std::string& query = "") {
    return server_->client().Post(("/v1/jobs" + query).c_str(), body, "application/x-ply");
  }
  static inline Medmeshd* server_ = nullptr;
  static inline Contract* contract_ = nullptr;
};

TEST_F(ServerJobs, LifecycleWithProgress) {
  const auto created = submit(big_input());
  ASSERT_TRUE(created);
  ASSERT_EQ(created->status, 202) << created->body;
  contract_->check("POST", "/v1/jobs", created);
  const json job = json::parse(created->body);
  const std::string id = job["id"];
  EXPECT_TRUE(std::regex_match(id, std::regex("[0-9a-f]{32}")));
  EXPECT_EQ(created->get_header_value("Location"), "/v1/jobs/" + id);

  const auto early = server_->client().Get(("/v1/jobs/" + id + "/result").c_str());
  ASSERT_TRUE(early);
  if (early->status == 409)
    contract_->check("GET", "/v1/jobs/{id}/result", early);
  else
    EXPECT_EQ(early->status, 200);

  // Watch it run: a stage name and a fraction strictly inside (0, 1) at some point.
  std::set<std::string> stages;
  bool mid_progress = false;
  json last = poll(*server_, id, [&](const json& j) {
    if (j.value("state", "") == "running") {
      stages.insert(j["progress"]["stage"].get<std::string>());
      const double f = j["progress"]["fraction"];
      mid_progress = mid_progress || (f > 0 && f < 1);
    }
    return finished(j);
  });
  ASSERT_EQ(last["state"], "succeeded") << last.dump();
  EXPECT_TRUE(mid_progress);
  EXPECT_GE(stages.size(), 2u);
  EXPECT_GT(last["stats"]["faces"].get<int>(), 10000);
  EXPECT_EQ(last["stats"]["model"], "tiny");
  EXPECT_GT(last["expires_in_s"].get<double>(), 0.0);
  const auto status = server_->client().Get(("/v1/jobs/" + id).c_str());
  contract_->check("GET", "/v1/jobs/{id}", status);

  const auto result = server_->client().Get(("/v1/jobs/" + id + "/result").c_str());
  ASSERT_EQ(result->status, 200);
  contract_->check("GET", "/v1/jobs/{id}/result", result);
  // Forget it (before --job-ttl-s 2 would), then compare with the synchronous answer.
  const auto forget = server_->client().Delete(("/v1/jobs/" + id).c_str());
  ASSERT_EQ(forget->status, 204);
  contract_->check("DELETE", "/v1/jobs/{id}", forget);
  EXPECT_EQ(server_->client().Get(("/v1/jobs/" + id).c_str())->status, 404);
  const auto sync = server_->client().Post("/v1/optimize", big_input(), "application/x-ply");
  ASSERT_EQ(sync->status, 200);
  EXPECT_EQ(result->body, sync->body);  // same work, same bytes
  EXPECT_EQ(result->get_header_value("X-Medmesh-Faces"), sync->get_header_value("X-Medmesh-Faces"));
}

TEST_F(ServerJobs, CancelRunningAndQueued) {
  const std::string running = json::parse(submit(big_input())->body)["id"];
  const std::string queued = json::parse(submit(big_input())->body)["id"];
  const json seen = poll(*server_, running, [](const json& j) { return j.value("state", "") != "queued"; });
  ASSERT_EQ(seen["state"], "running") << seen.dump();
  EXPECT_EQ(get_json(*server_, "/v1/jobs/" + queued)["state"], "queued");

  const auto cancel_queued = server_->client().Delete(("/v1/jobs/" + queued).c_str());
  ASSERT_EQ(cancel_queued->status, 202);
  contract_->check("DELETE", "/v1/jobs/{id}", cancel_queued);
  const auto cancel_running = server_->client().Delete(("/v1/jobs/" + running).c_str());
  ASSERT_EQ(cancel_running->status, 202);
  EXPECT_TRUE(json::parse(cancel_running->body)["cancel_requested"].get<bool>());

  const auto t0 = std::chrono::steady_clock::now();
  const json stopped = poll(*server_, running, finished, 10);
  EXPECT_EQ(stopped["state"], "cancelled") << stopped.dump();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);  // next stage boundary
  EXPECT_EQ(poll(*server_, queued, finished, 10)["state"], "cancelled");
  const auto result = server_->client().Get(("/v1/jobs/" + running + "/result").c_str());
  EXPECT_EQ(result->status, 410);  // was 499, not a standard status
  contract_->check("GET", "/v1/jobs/{id}/result", result);
  // The worker is free again.
  const std::string next =
      json::parse(submit(as_string(io::write_mesh(staircase_sphere(6.0), io::MeshFormat::Ply)))->body)["id"];
  EXPECT_EQ(poll(*server_, next, finished)["state"], "succeeded");
}

TEST_F(ServerJobs, FailuresAreReportedAsProblems) {
  // Sniffs as PLY, fails to decode: accepted at submit, failed on the worker.
  const std::string broken = big_input().substr(0, big_input().size() / 2);
  const auto created = submit(broken);
  ASSERT_EQ(created->status, 202);
  const std::string id = json::parse(created->body)["id"];
  const json done = poll(*server_, id, finished);
  ASSERT_EQ(done["state"], "failed");
  EXPECT_EQ(done["error"]["status"], 400);
  EXPECT_FALSE(done["error"]["detail"].get<std::string>().empty());
  const auto result = server_->client().Get(("/v1/jobs/" + id + "/result").c_str());
  EXPECT_EQ(result->status, 400);
  contract_->check("GET", "/v1/jobs/{id}/result", result);
  // Validation errors answer at submit time, before a job exists.
  const auto bad = submit(big_input(), "?format=gif");
  EXPECT_EQ(bad->status, 400);
  contract_->check("POST", "/v1/jobs", bad);
}

// A client that lost the 202 retries with its Idempotency-Key: the same job, not a second one.
TEST_F(ServerJobs, AnIdempotencyKeyGivesARetryTheSameJob) {
  const std::string small = as_string(io::write_mesh(staircase_sphere(5.0), io::MeshFormat::Ply));
  auto post = [&](const std::string& key, const std::string& query = "?pipeline=cascade") {
    return server_->client().Post(("/v1/jobs" + query).c_str(), {{"Idempotency-Key", key}}, small, "application/x-ply");
  };
  const auto first = post("retry-7f3a");
  ASSERT_TRUE(first);
  ASSERT_EQ(first->status, 202) << first->body;
  EXPECT_FALSE(first->has_header("Idempotent-Replayed"));
  const std::string id = json::parse(first->body)["id"];

  const auto again = post("retry-7f3a");
  ASSERT_EQ(again->status, 202) << again->body;
  contract_->check("POST", "/v1/jobs", again);
  EXPECT_EQ(json::parse(again->body)["id"], id);
  EXPECT_EQ(again->get_header_value("Location"), "/v1/jobs/" + id);
  EXPECT_EQ(again->get_header_value("Idempotent-Replayed"), "true");
  ASSERT_EQ(poll(*server_, id, finished)["state"], "succeeded");
  EXPECT_EQ(json::parse(post("retry-7f3a")->body)["id"], id) << "a finished job is still the key's answer";

  // Multipart retries carry a new boundary each time; they are still the same request.
  const httplib::MultipartFormDataItems part{{"file", small, "sphere.ply", "application/x-ply"}};
  const auto m1 = server_->client().Post("/v1/jobs?pipeline=cascade", {{"Idempotency-Key", "multi"}}, part);
  const auto m2 = server_->client().Post("/v1/jobs?pipeline=cascade", {{"Idempotency-Key", "multi"}}, part);
  ASSERT_EQ(m1->status, 202) << m1->body;
  ASSERT_EQ(m2->status, 202) << m2->body;
  EXPECT_EQ(json::parse(m1->body)["id"], json::parse(m2->body)["id"]);
  EXPECT_NE(json::parse(m1->body)["id"], id);

  // The key with other parameters is another request: refused, nothing queued.
  const auto reused = post("retry-7f3a", "?pipeline=cascade&stages=1");
  expect_problem(*contract_, reused, 422, "/v1/jobs", "POST");
  EXPECT_NE(reused->body.find("Idempotency-Key"), std::string::npos) << reused->body;
  expect_problem(*contract_, post(std::string(256, 'k')), 400, "/v1/jobs", "POST");
  expect_problem(*contract_, post("has space"), 400, "/v1/jobs", "POST");

  // Once the job is forgotten its key is free again.
  ASSERT_EQ(server_->client().Delete(("/v1/jobs/" + id).c_str())->status, 204);
  const auto fresh = post("retry-7f3a");
  ASSERT_EQ(fresh->status, 202) << fresh->body;
  EXPECT_NE(json::parse(fresh->body)["id"], id);
  EXPECT_FALSE(fresh->has_header("Idempotent-Replayed"));
  poll(*server_, json::parse(fresh->body)["id"], finished);
}

TEST_F(ServerJobs, JobsExpireAndIdsAreUnguessable) {
  std::set<std::string> ids;
  const std::string small = as_string(io::write_mesh(staircase_sphere(5.0), io::MeshFormat::Ply));
  // The cascade: fast under the sanitizers too, so no job outlives its 2 s TTL before it is polled.
  for (int i = 0; i < 3; ++i)
    ids.insert(json::parse(submit(small, "?pipeline=cascade")->body)["id"].get<std::string>());
  EXPECT_EQ(ids.size(), 3u);
  for (const auto& id : ids) ASSERT_EQ(poll(*server_, id, finished)["state"], "succeeded");
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // --job-ttl-s 2
  for (const auto& id : ids) {
    const auto r = server_->client().Get(("/v1/jobs/" + id).c_str());
    EXPECT_EQ(r->status, 404);
    contract_->check("GET", "/v1/jobs/{id}", r);
  }
}

}  // namespace
}  // namespace medmesh::test
