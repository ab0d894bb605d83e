// medmeshd under load over loopback: concurrent clients each get their own result, a full queue
// answers 503 + Retry-After, health and metrics answer while every worker is busy, the deadline
// answers 504 and frees the worker, and SIGTERM lets in-flight work finish before exit 0.
#include <future>

#include "server_support.hpp"

namespace medmesh::test {
namespace {

const std::string& big_input() {
  static const std::string ply = as_string(io::write_mesh(staircase_sphere(45.0), io::MeshFormat::Ply));
  return ply;
}

httplib::Result post(const Medmeshd& server, const std::string& body, const std::string& request_id = "") {
  httplib::Headers h;
  if (!request_id.empty()) h.emplace("X-Request-Id", request_id);
  return server.client().Post("/v1/optimize", h, body, "application/x-ply");
}

// Waits until the service reports `busy` busy workers and `queued` waiting jobs.
bool wait_for_load(const Medmeshd& server, int busy, int queued, double timeout_s = 20) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    const auto r = server.client().Get("/readyz");
    if (r) {
      const json j = json::parse(r->body, nullptr, false);
      if (j.value("workers_busy", -1) == busy && j.value("queue_depth", -1) == queued) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

TEST(ServerLoad, EightClientsOnTwoWorkersEachGetTheirOwnResult) {
  Medmeshd server({"--models", tiny_models_dir().string(), "--workers", "2", "--threads-per-job", "1", "--queue", "8"});
  Contract contract;
  std::vector<std::future<void>> clients;
  for (int i = 0; i < 8; ++i)
    clients.push_back(std::async(std::launch::async, [&, i] {
      const Mesh input = staircase_sphere(5.0 + 1.5 * i);  // a different size per client
      const auto res =
          post(server, as_string(io::write_mesh(input, io::MeshFormat::Ply)), "client-" + std::to_string(i));
      ASSERT_TRUE(res) << i;
      ASSERT_EQ(res->status, 200) << i << ": " << res->body;
      contract.check("POST", "/v1/optimize", res);
      EXPECT_EQ(res->get_header_value("X-Request-Id"), "client-" + std::to_string(i));
      const double before = std::stod(res->get_header_value("X-Medmesh-Volume-Before"));
      EXPECT_NEAR(before, signed_volume(input), 1e-6 * signed_volume(input)) << i;  // its own input
      const Mesh out = decode_any(res->body);
      EXPECT_NEAR(signed_volume(out), std::stod(res->get_header_value("X-Medmesh-Volume-After")), 1e-3 * before) << i;
      const double r = 5.0 + 1.5 * i;
      EXPECT_NEAR(std::cbrt(signed_volume(out) * 3 / (4 * M_PI)), r, 0.15 * r) << i;
    }));
  for (auto& c : clients) c.get();
  const auto metrics = server.client().Get("/metrics");
  ASSERT_TRUE(metrics);
  EXPECT_NE(metrics->body.find("medmesh_requests_total{route=\"/v1/optimize\",method=\"POST\",code=\"200\"} 8"),
            std::string::npos)
      << metrics->body;
  EXPECT_NE(metrics->body.find("medmesh_jobs_total{state=\"succeeded\"} 8"), std::string::npos);
}

TEST(ServerLoad, FullQueueAnswers503AndHealthStaysResponsive) {
  Medmeshd server({"--models", tiny_models_dir().string(), "--workers", "1", "--threads-per-job", "1", "--queue", "1"});
  Contract contract;
  auto running = std::async(std::launch::async, [&] { return post(server, big_input()); });
  ASSERT_TRUE(wait_for_load(server, 1, 0));
  auto queued = std::async(std::launch::async, [&] { return post(server, big_input()); });
  ASSERT_TRUE(wait_for_load(server, 1, 1));

  const auto refused = post(server, big_input());
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 503) << refused->body;
  EXPECT_EQ(refused->get_header_value("Retry-After"), "2");
  contract.check("POST", "/v1/optimize", refused);
  const auto job_refused = server.client().Post("/v1/jobs", big_input(), "application/x-ply");
  EXPECT_EQ(job_refused->status, 503);
  contract.check("POST", "/v1/jobs", job_refused);

  // Every worker busy and the queue full: probes still answer, quickly.
  for (const char* path : {"/healthz", "/metrics", "/v1/models", "/readyz"}) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = server.client().Get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.5) << path;
    EXPECT_EQ(r->status, std::string(path) == "/readyz" ? 503 : 200) << path;
    contract.check("GET", path, r);
  }
  const auto metrics = server.client().Get("/metrics")->body;
  EXPECT_NE(metrics.find("medmesh_workers_busy 1"), std::string::npos);
  EXPECT_NE(metrics.find("medmesh_queue_depth 1"), std::string::npos);
  EXPECT_NE(metrics.find("medmesh_rejected_total{reason=\"queue_full\"} 2"), std::string::npos);

  EXPECT_EQ(running.get()->status, 200);
  EXPECT_EQ(queued.get()->status, 200);
  EXPECT_EQ(server.client().Get("/readyz")->status, 200);
}

TEST(ServerLoad, DeadlineAnswers504AndCancelsTheWork) {
  Medmeshd server(
      {"--models", tiny_models_dir().string(), "--workers", "1", "--threads-per-job", "1", "--deadline-s", "0.3"});
  Contract contract;
  // The paper's cascade on a staircase sphere of ~100k faces: several times the deadline, with stage
  // boundaries to stop at (the 45 mm sphere took about the deadline itself once the cascade got faster,
  // and sometimes finished in time). Made before the clock starts: under TSan making it took ~1 s.
  const std::string late_input = as_string(io::write_mesh(staircase_sphere(80.0), io::MeshFormat::Ply));
  const auto t0 = std::chrono::steady_clock::now();
  const auto late = server.client().Post("/v1/optimize?pipeline=cascade", late_input, "application/x-ply");
  ASSERT_TRUE(late);
  ASSERT_EQ(late->status, 504) << (late->status == 200 ? "a mesh in time" : late->body);
  contract.check("POST", "/v1/optimize", late);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.5);
  // The cancelled work stops at its next stage boundary, freeing the worker for the next request.
  ASSERT_TRUE(wait_for_load(server, 0, 0, 5));
  // A 320-face mesh through the paper's cascade, which answers within the 0.3 s deadline even under
  // the sanitizers on a loaded machine (no grid recovery, no reconstruction).
  const auto small =
      server.client().Post("/v1/optimize?pipeline=cascade",
                           as_string(io::write_mesh(icosphere(4.0, 2), io::MeshFormat::Ply)), "application/x-ply");
  ASSERT_TRUE(small);
  EXPECT_EQ(small->status, 200) << small->body;
}

TEST(ServerLoad, SigtermDrainsInFlightWork) {
  Medmeshd server(
      {"--models", tiny_models_dir().string(), "--workers", "1", "--threads-per-job", "1", "--grace-s", "30"});
  auto in_flight = std::async(std::launch::async, [&] { return post(server, big_input()); });
  ASSERT_TRUE(wait_for_load(server, 1, 0));
  server.signal(SIGTERM);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const auto during = server.client().Get("/readyz");
  if (during) {
    EXPECT_EQ(during->status, 503);  // draining (or already closed)
  }
  const auto refused = post(server, big_input());
  if (refused) {
    EXPECT_EQ(refused->status, 503);
  }
  const auto res = in_flight.get();
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_GT(decode_any(res->body).num_faces(), 10000u);
  EXPECT_EQ(server.wait_exit(30), 0) << server.log();
  EXPECT_NE(server.log().find("\"msg\":\"stopped\""), std::string::npos);
}

// Every line the service writes is a JSON record, a crash included (its last record before dying).
TEST(ServerLoad, EveryLogLineIsJsonACrashIncluded) {
  if (!io::sandbox_caps_memory()) GTEST_SKIP() << "AddressSanitizer reports fatal signals itself";
  Medmeshd server({"--models", tiny_models_dir().string()});
  // Inputs that make decoding libraries talk (bad NIfTI and NRRD headers) go through the sandbox.
  const auto nifti = server.client().Post("/v1/optimize", std::string(348, 'x'), "application/x-nifti");
  EXPECT_EQ(nifti->status, 400) << nifti->body;
  const auto nrrd =
      server.client().Post("/v1/optimize", "NRRD0004\ntype: float\ndimension: 9\n\n", "application/x-nrrd");
  EXPECT_GE(nrrd->status, 400) << nrrd->body;
  EXPECT_EQ(post(server, big_input())->status, 200);
  server.signal(SIGSEGV);
  EXPECT_EQ(server.wait_exit(30), 128 + SIGSEGV);
  std::istringstream lines(server.log());
  std::string line, last;
  int records = 0;
  while (std::getline(lines, line)) {
    EXPECT_FALSE(json::parse(line, nullptr, false).is_discarded()) << "not JSON: " << line;
    last = line;
    ++records;
  }
  EXPECT_GT(records, 3);
  const json fatal = json::parse(last, nullptr, false);
  EXPECT_EQ(fatal.value("msg", ""), "fatal signal") << last;
  EXPECT_EQ(fatal.value("signal", ""), "SIGSEGV") << last;
}

}  // namespace
}  // namespace medmesh::test
