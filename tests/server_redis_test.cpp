// Replicas on one Redis (--redis): a real redis-server on a free loopback port, started by the tests,
// and real medmeshd processes. Any replica answers for any job, a replica killed with SIGKILL loses
// no job, a job that keeps killing its replica fails, and an outage of Redis is a 503 that heals.
#include "redis_client.hpp"
#include "server_support.hpp"

namespace medmesh::test {
namespace {

using server::RedisPool;
using server::RedisReply;

constexpr const char* kPassword = "correct horse battery staple";

int free_loopback_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(fd);
  return ntohs(addr.sin_port);
}

std::string redis_server_path() {
  for (const char* p : {"/usr/bin/redis-server", "/usr/local/bin/redis-server"})
    if (std::filesystem::exists(p)) return p;
  return {};
}

// redis-server as a child process on loopback with a password, no persistence; stop() and start()
// again on the same port model an outage.
class RedisServer {
 public:
  RedisServer() : port_(free_loopback_port()) { start(); }
  ~RedisServer() { stop(); }
  RedisServer(const RedisServer&) = delete;
  RedisServer& operator=(const RedisServer&) = delete;

  void start() {
    const std::string port = std::to_string(port_), path = redis_server_path();
    pid_ = ::fork();
    if (pid_ == 0) {  // async-signal-safe calls only until exec
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      const int null = ::open("/dev/null", O_WRONLY);
      ::dup2(null, 1);
      ::execl(path.c_str(), "redis-server", "--port", port.c_str(), "--bind", "127.0.0.1", "--save", "", "--appendonly",
              "no", "--requirepass", kPassword, "--dir", "/tmp", static_cast<char*>(nullptr));
      ::_exit(127);
    }
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    client_ = std::make_unique<RedisPool>(server::parse_redis_url(url()), std::chrono::milliseconds(500),
                                          std::chrono::milliseconds(2000));
    while (std::chrono::steady_clock::now() < until) {
      try {
        if (client_->command({"PING"}).text == "PONG") return;
      } catch (const server::RedisUnavailable&) {}
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "redis-server did not answer on port " << port_;
  }

  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

  std::string url() const { return "redis://:" + std::string(kPassword) + "@127.0.0.1:" + std::to_string(port_); }
  RedisReply command(const std::vector<std::string_view>& args) const { return client_->command(args); }

 private:
  int port_;
  pid_t pid_ = -1;
  std::unique_ptr<RedisPool> client_;
};

// ~60k faces: about a second on one thread with the tiny model, long enough to kill its replica.
const std::string& big_input() {
  static const std::string ply = as_string(io::write_mesh(staircase_sphere(45.0), io::MeshFormat::Ply));
  return ply;
}

class ServerRedis : public ::testing::Test {
 protected:
  void SetUp() override {
    if (redis_server_path().empty()) GTEST_SKIP() << "redis-server is not installed (apt-get install redis-server)";
    redis_ = std::make_unique<RedisServer>();
    prefix_ = "t" + std::to_string(::getpid()) + "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
  }

  // A replica: one worker of one thread. Claims go stale after 5 s (after 2 s where a takeover is the
  // point: renewed every 0.5 s, so a loaded machine never loses a live claim).
  std::unique_ptr<Medmeshd> replica(std::vector<std::string> extra = {}, const std::string& visibility_s = "5") const {
    std::vector<std::string> args{"--models",
                                  tiny_models_dir().string(),
                                  "--workers",
                                  "1",
                                  "--threads-per-job",
                                  "1",
                                  "--redis",
                                  redis_->url(),
                                  "--redis-prefix",
                                  prefix_,
                                  "--redis-visibility-s",
                                  visibility_s};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<Medmeshd>(args);
  }

  static std::string submit(Medmeshd& server, const std::string& body) {
    const auto r = server.client().Post("/v1/jobs", body, "application/x-ply");
    if (!r || r->status != 202) {
      ADD_FAILURE() << "submit: " << (r ? r->body : httplib::to_string(r.error()));
      return {};
    }
    return json::parse(r->body)["id"];
  }

  // The replica process that holds job `id` (from the owner field: host-pid-random), 0 when none.
  pid_t owner_pid(const std::string& id) const {
    const RedisReply r = redis_->command({"HGET", prefix_ + ":job:" + id, "owner"});
    const std::string owner = r.text;
    const auto end = owner.rfind('-');
    const auto start = end == std::string::npos ? end : owner.rfind('-', end - 1);
    if (start == std::string::npos) return 0;
    return static_cast<pid_t>(std::atoi(owner.substr(start + 1, end - start - 1).c_str()));
  }

  pid_t wait_for_owner(const std::string& id, pid_t not_this = 0) const {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < until) {
      const pid_t p = owner_pid(id);
      if (p > 0 && p != not_this) return p;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return 0;
  }

  std::vector<std::string> keys() const {
    const RedisReply r = redis_->command({"KEYS", prefix_ + ":*"});
    std::vector<std::string> out;
    for (const auto& e : r.elements) out.push_back(e.text);
    return out;
  }

  std::unique_ptr<RedisServer> redis_;
  std::string prefix_;
  Contract contract_;
};

TEST_F(ServerRedis, AnyReplicaAnswersForAnyJobWithTheSingleProcessBytes) {
  const auto a = replica(), b = replica();
  const std::string id = submit(*a, big_input());
  const json done = poll(*b, id, finished);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["attempts"], 1);
  EXPECT_EQ(done["stats"]["model"], "tiny");
  contract_.check("GET", "/v1/jobs/{id}", b->client().Get(("/v1/jobs/" + id).c_str()));

  const auto from_b = b->client().Get(("/v1/jobs/" + id + "/result").c_str());
  const auto from_a = a->client().Get(("/v1/jobs/" + id + "/result").c_str());
  ASSERT_TRUE(from_a && from_b);
  ASSERT_EQ(from_b->status, 200);
  contract_.check("GET", "/v1/jobs/{id}/result", from_b);
  EXPECT_EQ(from_a->body, from_b->body);
  EXPECT_EQ(from_a->get_header_value("ETag"), from_b->get_header_value("ETag"));

  // The same request answered synchronously by one process (no Redis involved): the same bytes.
  Medmeshd alone({"--models", tiny_models_dir().string(), "--workers", "1", "--threads-per-job", "1"});
  const auto sync = alone.client().Post("/v1/optimize", big_input(), "application/x-ply");
  ASSERT_TRUE(sync);
  ASSERT_EQ(sync->status, 200);
  EXPECT_EQ(from_b->body, sync->body);
  EXPECT_EQ(from_b->get_header_value("X-Medmesh-Faces"), sync->get_header_value("X-Medmesh-Faces"));

  // Forgotten on A: gone everywhere, with its keys.
  const auto forget = a->client().Delete(("/v1/jobs/" + id).c_str());
  ASSERT_TRUE(forget);
  ASSERT_EQ(forget->status, 204);
  EXPECT_EQ(b->client().Get(("/v1/jobs/" + id).c_str())->status, 404);
  EXPECT_EQ(keys(), std::vector<std::string>{prefix_ + ":queue"});
}

// A retry with the same Idempotency-Key gets the same job whichever replica it reaches; the key
// goes with its job.
TEST_F(ServerRedis, AnIdempotencyKeyIsHonouredByEveryReplica) {
  const auto a = replica(), b = replica();
  const std::string small = as_string(io::write_mesh(staircase_sphere(5.0), io::MeshFormat::Ply));
  auto post = [&](Medmeshd& to, const std::string& query = "") {
    return to.client().Post(("/v1/jobs" + query).c_str(), {{"Idempotency-Key", "night-batch-0042"}}, small,
                            "application/x-ply");
  };
  const auto first = post(*a);
  ASSERT_TRUE(first);
  ASSERT_EQ(first->status, 202) << first->body;
  const std::string id = json::parse(first->body)["id"];
  const auto retry = post(*b);
  ASSERT_EQ(retry->status, 202) << retry->body;
  contract_.check("POST", "/v1/jobs", retry);
  EXPECT_EQ(json::parse(retry->body)["id"], id);
  EXPECT_EQ(retry->get_header_value("Idempotent-Replayed"), "true");
  expect_problem(contract_, post(*b, "?stages=1"), 422, "/v1/jobs", "POST");
  ASSERT_EQ(poll(*b, id, finished)["state"], "succeeded");
  EXPECT_EQ(json::parse(post(*a)->body)["id"], id);

  ASSERT_EQ(b->client().Delete(("/v1/jobs/" + id).c_str())->status, 204);
  EXPECT_EQ(keys(), std::vector<std::string>{prefix_ + ":queue"}) << "the key is forgotten with its job";
  const auto fresh = post(*a);
  ASSERT_EQ(fresh->status, 202);
  EXPECT_NE(json::parse(fresh->body)["id"], id);
}

TEST_F(ServerRedis, DeleteCancelsWhereverTheJobRuns) {
  // ~150k faces, a few seconds: the cancel has to cross from one replica to the other mid-run.
  static const std::string longer = as_string(io::write_mesh(staircase_sphere(70.0), io::MeshFormat::Ply));
  const auto a = replica(), b = replica();
  const std::string running = submit(*a, longer);
  const pid_t holder = wait_for_owner(running);
  ASSERT_GT(holder, 0);
  Medmeshd& other = holder == a->pid() ? *b : *a;
  // Cancelled mid-run: the owner has reported a stage (it reports every 0.1 s).
  const json seen =
      poll(other, running, [](const json& j) { return !j["progress"]["stage"].get<std::string>().empty(); });
  ASSERT_EQ(seen["state"], "running") << seen.dump();
  const auto cancel = other.client().Delete(("/v1/jobs/" + running).c_str());
  ASSERT_TRUE(cancel);
  ASSERT_EQ(cancel->status, 202) << cancel->body;
  contract_.check("DELETE", "/v1/jobs/{id}", cancel);
  EXPECT_TRUE(json::parse(cancel->body)["cancel_requested"].get<bool>());
  const json stopped = poll(other, running, finished, 10);
  EXPECT_EQ(stopped["state"], "cancelled") << stopped.dump();
  EXPECT_EQ(other.client().Get(("/v1/jobs/" + running + "/result").c_str())->status, 410);
}

TEST_F(ServerRedis, AKilledReplicasJobIsFinishedByAnother) {
  const auto a = replica({}, "2"), b = replica({}, "2");
  const std::string id = submit(*a, big_input());
  const pid_t holder = wait_for_owner(id);
  ASSERT_GT(holder, 0);
  Medmeshd& victim = holder == a->pid() ? *a : *b;
  Medmeshd& survivor = holder == a->pid() ? *b : *a;
  victim.signal(SIGKILL);
  EXPECT_EQ(victim.wait_exit(10), 128 + SIGKILL);

  const json done = poll(survivor, id, finished, 60);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["attempts"], 2);  // the killed run and the one that finished
  const auto result = survivor.client().Get(("/v1/jobs/" + id + "/result").c_str());
  const auto sync = survivor.client().Post("/v1/optimize", big_input(), "application/x-ply");
  ASSERT_TRUE(result && sync);
  ASSERT_EQ(result->status, 200);
  EXPECT_EQ(result->body, sync->body);
  // Nothing left queued or claimed.
  EXPECT_EQ(redis_->command({"XLEN", prefix_ + ":queue"}).integer, 0);
}

TEST_F(ServerRedis, AReplicaShuttingDownHandsItsJobBackAtOnce) {
  // --grace-s 0: SIGTERM cancels the running job; it goes back to the queue as a new entry, its
  // attempt not counted, and the other replica takes it without waiting for the claim to go stale.
  const auto a = replica({"--grace-s", "0"}), b = replica({"--grace-s", "0"});
  const std::string id = submit(*a, big_input());
  const pid_t holder = wait_for_owner(id);
  ASSERT_GT(holder, 0);
  Medmeshd& leaving = holder == a->pid() ? *a : *b;
  Medmeshd& staying = holder == a->pid() ? *b : *a;
  leaving.signal(SIGTERM);
  EXPECT_EQ(leaving.wait_exit(20), 0);
  const json done = poll(staying, id, finished, 60);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["attempts"], 1);  // a takeover of a stale claim would have counted a second
  EXPECT_NE(leaving.log().find("draining"), std::string::npos);
}

TEST_F(ServerRedis, AJobThatKeepsKillingItsReplicaFails) {
  // Each replica that claims the job is killed, as an input that crashes or exhausts its worker would.
  const std::vector<std::string> two_attempts{"--redis-max-attempts", "2"};
  auto first = replica(two_attempts, "2");
  const std::string id = submit(*first, big_input());
  pid_t seen = 0;
  for (int attempt = 1; attempt <= 2; ++attempt) {
    const pid_t holder = wait_for_owner(id, seen);
    ASSERT_EQ(holder, first->pid()) << "attempt " << attempt;
    first->signal(SIGKILL);
    first->wait_exit(10);
    seen = holder;
    first = replica(two_attempts, "2");
  }
  const json done = poll(*first, id, finished, 60);
  ASSERT_EQ(done["state"], "failed") << done.dump();
  EXPECT_EQ(done["attempts"], 2);
  EXPECT_EQ(done["error"]["status"], 500);
  EXPECT_NE(done["error"]["detail"].get<std::string>().find("started 2 times"), std::string::npos);
  const auto result = first->client().Get(("/v1/jobs/" + id + "/result").c_str());
  expect_problem(contract_, result, 500, "/v1/jobs/{id}/result", "GET");
  // The replica keeps working.
  const std::string next = submit(*first, as_string(io::write_mesh(staircase_sphere(6.0), io::MeshFormat::Ply)));
  EXPECT_EQ(poll(*first, next, finished)["state"], "succeeded");
}

TEST_F(ServerRedis, AFailureQuotingBytesThatAreNotUtf8IsStoredAndTheReplicaStaysUp) {
  // The PLY reader's error quotes the unknown format token: bytes 0xff 0xfe must reach the stored
  // problem (replaced), not abort the replica that writes it.
  const auto a = replica(), b = replica();
  const std::string ply =
      "ply\nformat \xff\xfe 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const std::string id = submit(*a, ply);
  ASSERT_FALSE(id.empty());
  const json done = poll(*b, id, finished);
  ASSERT_EQ(done["state"], "failed") << done.dump();
  EXPECT_EQ(done["error"]["status"], 400);
  EXPECT_EQ(done["attempts"], 1);
  EXPECT_TRUE(a->running() && b->running());
  const std::string next = submit(*b, as_string(io::write_mesh(staircase_sphere(6.0), io::MeshFormat::Ply)));
  EXPECT_EQ(poll(*a, next, finished)["state"], "succeeded");
}

TEST_F(ServerRedis, AnOutageIs503AndHealsWithoutARestart) {
  const auto a = replica();
  redis_->stop();
  int status = 0;
  json ready;
  for (int i = 0; i < 200 && status != 503; ++i) {
    ready = get_json(*a, "/readyz", &status);
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  ASSERT_EQ(status, 503) << ready.dump();
  EXPECT_NE(ready["reasons"].dump().find("job store unreachable"), std::string::npos) << ready.dump();
  EXPECT_EQ(ready["reasons"].dump().find(kPassword), std::string::npos);  // the password is never shown

  const auto refused = a->client().Post("/v1/jobs", big_input(), "application/x-ply");
  expect_problem(contract_, refused, 503, "/v1/jobs", "POST");
  EXPECT_NE(refused->body.find("job store (Redis"), std::string::npos) << refused->body;
  EXPECT_EQ(refused->body.find(kPassword), std::string::npos);
  EXPECT_FALSE(refused->get_header_value("Retry-After").empty());
  expect_problem(contract_, a->client().Get("/v1/jobs/0123456789abcdef0123456789abcdef"), 503, "/v1/jobs/{id}", "GET");
  // Synchronous work needs no store.
  const auto sync = a->client().Post("/v1/optimize", big_input(), "application/x-ply");
  ASSERT_TRUE(sync);
  EXPECT_EQ(sync->status, 200);

  redis_->start();  // empty: the stream and its group are created again
  for (int i = 0; i < 200 && status != 200; ++i) {
    get_json(*a, "/readyz", &status);
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  ASSERT_EQ(status, 200);
  const std::string id = submit(*a, big_input());
  EXPECT_EQ(poll(*a, id, finished)["state"], "succeeded");
  EXPECT_EQ(a->log().find(kPassword), std::string::npos);
}

TEST_F(ServerRedis, TheSharedQueueIsBoundedAndKeysExpireWithTheirJobs) {
  // Capacity 2 across both replicas: two jobs in the system, the third is refused by either.
  const std::vector<std::string> small{"--queue", "2", "--job-ttl-s", "3"};
  const auto a = replica(small), b = replica(small);
  const std::string first = submit(*a, big_input());
  const std::string second = submit(*b, big_input());
  const auto third = b->client().Post("/v1/jobs", big_input(), "application/x-ply");
  expect_problem(contract_, third, 503, "/v1/jobs", "POST");
  EXPECT_NE(third->body.find("across all replicas"), std::string::npos) << third->body;
  const auto metrics = a->client().Get("/metrics");
  ASSERT_TRUE(metrics);
  EXPECT_NE(metrics->body.find("medmesh_shared_queue_depth 2"), std::string::npos);
  EXPECT_NE(metrics->body.find("medmesh_job_store_up 1"), std::string::npos);

  // Both polled in one loop: one may finish seconds before the other on a loaded machine, and its
  // keys expire --job-ttl-s after that.
  std::set<std::string> done;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (done.size() < 2 && std::chrono::steady_clock::now() < until) {
    for (const auto& id : {first, second}) {
      if (done.count(id)) continue;
      const json j = get_json(*a, "/v1/jobs/" + id);
      if (!finished(j)) continue;
      EXPECT_EQ(j["state"], "succeeded") << j.dump();
      done.insert(id);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(done.size(), 2u);
  std::this_thread::sleep_for(std::chrono::milliseconds(4500));  // --job-ttl-s 3 (+1 s of rounding up)
  const auto expired = b->client().Get(("/v1/jobs/" + first).c_str());
  ASSERT_TRUE(expired);
  EXPECT_EQ(expired->status, 404);
  EXPECT_EQ(keys(), std::vector<std::string>{prefix_ + ":queue"});
}

}  // namespace
}  // namespace medmesh::test
