// The service's pieces without HTTP: flag and environment parsing with the compute budget, upload
// classification and query validation, jobs (states, cancel, deadline, errors), the job store's
// TTL and the worker pool's admission. The HTTP tests reach these only through a running medmeshd.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <memory>
#include <regex>
#include <set>
#include <thread>

#include "config.hpp"
#include "job_queue.hpp"
#include "medmesh/error.hpp"
#include "model_registry.hpp"
#include "request_parsing.hpp"
#include "test_support.hpp"
#include "worker_pool.hpp"

namespace medmesh::server {
namespace {

using namespace std::chrono_literals;

// parse_config over a fixed argv (argv[0] included).
std::optional<ServerConfig> parse(std::vector<std::string> args) {
  args.insert(args.begin(), "medmeshd");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  return parse_config(static_cast<int>(argv.size()), argv.data());
}

TEST(ServerConfig, FlagsWinOverEnvironmentWhichWinsOverDefaults) {
  const auto defaults = parse({"--cores", "4"});
  ASSERT_TRUE(defaults);
  EXPECT_EQ(defaults->port, 8080);
  EXPECT_EQ(defaults->workers, 2);  // cores / 2 jobs at once, each on cores / workers threads
  EXPECT_EQ(defaults->threads_per_job, 2);
  EXPECT_EQ(defaults->http_threads, defaults->workers + defaults->queue + 8);

  ::setenv("MEDMESHD_PORT", "9123", 1);
  ::setenv("MEDMESHD_MAX_BODY_MB", "3", 1);
  const auto from_env = parse({"--cores", "4"});
  const auto flag_wins = parse({"--cores", "4", "--port", "9200"});
  ::unsetenv("MEDMESHD_PORT");
  ::unsetenv("MEDMESHD_MAX_BODY_MB");
  ASSERT_TRUE(from_env && flag_wins);
  EXPECT_EQ(from_env->port, 9123);
  EXPECT_EQ(from_env->max_body_bytes(), 3u * 1024 * 1024);
  EXPECT_EQ(flag_wins->port, 9200);
  EXPECT_EQ(from_env->input_limits().max_input_bytes, from_env->max_body_bytes());
}

TEST(ServerConfig, BadValuesAndOversubscriptionAreClearErrors) {
  EXPECT_EQ(test::thrown_kind([] { parse({"--port", "70000"}); }), ErrorKind::InvalidArgument);
  EXPECT_EQ(test::thrown_kind([] { parse({"--log-level", "loud"}); }), ErrorKind::InvalidArgument);
  EXPECT_EQ(test::thrown_kind([] { parse({"--no-such-flag"}); }), ErrorKind::InvalidArgument);
  EXPECT_EQ(test::thrown_kind([] {
              parse({"--web-api-origin", "http://a.example; script-src *"});
            }),
            ErrorKind::InvalidArgument);
  try {
    parse({"--cores", "2", "--workers", "2", "--threads-per-job", "2"});
    FAIL() << "4 compute threads on 2 cores accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("exceed the 2 cores"), std::string::npos) << e.what();
  }
  EXPECT_EQ(test::thrown_kind([] {
              parse({"--cores", "2", "--queue", "10", "--http-threads", "5"});
            }),
            ErrorKind::InvalidArgument);  // waiting requests would starve /healthz
}

TEST(ServerConfig, TokenFileFirstLineTrimmedAndNeverQuotedInErrors) {
  const auto dir = test::temp_dir();
  const auto good = dir / "token", empty = dir / "empty-token";
  std::ofstream(good) << "s3cret-token\r\nsecond line\n";
  std::ofstream(empty) << "\n";
  const auto c = parse({"--cores", "2", "--token-file", good.string()});
  ASSERT_TRUE(c);
  EXPECT_EQ(c->token, "s3cret-token");
  try {
    parse({"--token-file", empty.string()});
    FAIL() << "an empty token accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("empty first line"), std::string::npos);
  }
  EXPECT_EQ(test::thrown_kind([&] {
              parse({"--token-file", (dir / "missing").string()});
            }),
            ErrorKind::InvalidArgument);
  EXPECT_EQ(test::thrown_kind([&] {
              parse({"--token", "a", "--token-file", good.string()});
            }),
            ErrorKind::InvalidArgument);
}

TEST(ServerConfig, RedisUrlPasswordAndItsRedaction) {
  const RedisEndpoint e = parse_redis_url("redis://:p%40ss@cache.internal:6380/2");
  EXPECT_EQ(e.host, "cache.internal");
  EXPECT_EQ(e.port, 6380);
  EXPECT_EQ(e.db, 2);
  EXPECT_EQ(e.password, "p%40ss");
  EXPECT_EQ(e.describe(), "redis://***@cache.internal:6380/2");  // what logs and problems show
  const RedisEndpoint plain = parse_redis_url("redis://10.0.0.5");
  EXPECT_EQ(plain.port, 6379);
  EXPECT_EQ(plain.db, 0);
  EXPECT_TRUE(plain.password.empty());
  EXPECT_EQ(parse_redis_url("redis://user:pw@h:1").password, "pw");
  for (const char* bad : {"rediss://h:6379", "http://h", "redis://", "redis://h:0", "redis://h:99999", "redis://h:x",
                          "redis://h/-1", "redis://h/db"})
    EXPECT_EQ(test::thrown_kind([&] { parse_redis_url(bad); }), ErrorKind::InvalidArgument) << bad;

  // The password file wins over the URL's; an unparsable URL fails at start.
  const auto file = test::temp_dir() / "redis-password";
  std::ofstream(file) << "from-file\n";
  const auto c = parse({"--cores", "2", "--redis", "redis://:in-url@h", "--redis-password-file", file.string()});
  ASSERT_TRUE(c);
  EXPECT_EQ(redis_endpoint(*c).password, "from-file");
  EXPECT_EQ(test::thrown_kind([] { parse({"--cores", "2", "--redis", "redis//h"}); }), ErrorKind::InvalidArgument);
  EXPECT_EQ(test::thrown_kind([] { parse({"--cores", "2", "--redis-prefix", "a b"}); }), ErrorKind::InvalidArgument);
}

Upload upload(std::string bytes, std::string content_type = "") {
  return Upload{std::make_shared<const std::string>(std::move(bytes)), std::move(content_type), "", false};
}

const std::string kPly =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

std::string nifti_header_bytes() {
  std::string h(352, '\0');
  h[0] = static_cast<char>(348 & 0xff);
  h[1] = static_cast<char>(348 >> 8);
  h.replace(344, 4, std::string("n+1\0", 4));
  return h;
}

TEST(RequestParsing, UploadsAreSniffedAndTheDeclaredTypeMustAgree) {
  const InputType ply = classify_upload(upload(kPly));
  EXPECT_FALSE(ply.volume);
  EXPECT_EQ(ply.mesh_format, io::MeshFormat::Ply);
  const InputType nii = classify_upload(upload(nifti_header_bytes(), "application/octet-stream"));
  EXPECT_TRUE(nii.volume);
  EXPECT_EQ(nii.volume_format, volume::VolumeFormat::Nifti);
  EXPECT_EQ(test::thrown_kind([&] { classify_upload(upload(kPly, "application/x-draco")); }),
            ErrorKind::UnsupportedFormat);
  EXPECT_EQ(test::thrown_kind([&] { classify_upload(upload(kPly, "image/png")); }), ErrorKind::UnsupportedFormat);
  EXPECT_EQ(test::thrown_kind([&] { classify_upload(upload("hello", "application/x-www-form-urlencoded")); }),
            ErrorKind::UnsupportedFormat);
  EXPECT_EQ(test::thrown_kind([&] { classify_upload(upload("not a mesh at all")); }), ErrorKind::UnsupportedFormat);
}

class QueryParsing : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::vector<std::string> problems;
    models_ = std::make_unique<ModelRegistry>(ModelRegistry::load(std::nullopt, problems));
  }
  static void TearDownTestSuite() { models_.reset(); }

  static OptimizeRequest parse_query(QueryMap query, const std::string& body = kPly) {
    HttpRequest r;
    r.method = "POST";
    r.path = "/v1/optimize";
    r.query = std::move(query);
    r.upload = upload(body);
    return parse_optimize_request(r, *models_);
  }
  static std::string message_of(QueryMap query, const std::string& body = kPly) {
    try {
      parse_query(std::move(query), body);
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
      return e.what();
    }
    return "accepted";
  }
  static inline std::unique_ptr<ModelRegistry> models_;
};

TEST_F(QueryParsing, ValidParametersReachTheJob) {
  const OptimizeRequest r = parse_query(
      {{"stages", "1"}, {"format", "ply"}, {"slice_direction", "0,0,2"}, {"pipeline", "cascade"}, {"decimate", "0.5"}});
  EXPECT_EQ(r.job.params.stages, 1);
  EXPECT_EQ(r.output, io::MeshFormat::Ply);
  ASSERT_TRUE(r.job.params.slice_direction);
  EXPECT_NEAR((*r.job.params.slice_direction - Vec3::UnitZ()).norm(), 0.0, 1e-12);  // unit length
  EXPECT_EQ(r.job.params.mask_pipeline, cascade::MaskPipeline::Cascade);
  EXPECT_TRUE(r.job.decimate.has_value());
  EXPECT_EQ(r.job.model, &models_->default_model().model);
  const OptimizeRequest defaults = parse_query({});
  EXPECT_EQ(defaults.output, io::MeshFormat::Draco);
  EXPECT_EQ(defaults.quantization_bits, 16);
}

TEST_F(QueryParsing, EachBadParameterIsNamedInItsError) {
  const auto total = std::to_string(models_->default_model().model.stages.size());
  EXPECT_NE(message_of({{"colour", "red"}}).find("unknown query parameter 'colour'"), std::string::npos);
  EXPECT_NE(message_of({{"stages", "1"}, {"stages", "2"}}).find("given more than once"), std::string::npos);
  EXPECT_NE(message_of({{"stages", "99"}}).find("[0, " + total + "]"), std::string::npos);
  EXPECT_NE(message_of({{"stages", "1.5"}}).find("stages"), std::string::npos);
  EXPECT_NE(message_of({{"decimate", "0.5x"}}).find("query parameter decimate='0.5x' is not a number"),
            std::string::npos);
  EXPECT_NE(message_of({{"model", "nope"}}).find("unknown model 'nope'"), std::string::npos);
  EXPECT_NE(message_of({{"pipeline", "magic"}}).find("pipeline must be"), std::string::npos);
  EXPECT_NE(message_of({{"slice_direction", "0,0,0"}}).find("slice_direction"), std::string::npos);
  EXPECT_NE(message_of({{"format", "fbx"}}).find("format must be"), std::string::npos);
  EXPECT_NE(message_of({{"format", "ply"}, {"quantization", "12"}}).find("quantization applies to format=drc"),
            std::string::npos);
  EXPECT_NE(message_of({{"label", "1"}}).find("apply to mask volumes"), std::string::npos);
  EXPECT_NE(message_of({{"frame", "ras"}}).find("frame needs a mask volume"), std::string::npos);
  EXPECT_NE(message_of({{"decimate_error", "0.1"}}).find("decimate_error needs decimate"), std::string::npos);
  EXPECT_EQ(test::thrown_kind([&] { parse_query({}, ""); }), ErrorKind::InvalidInput);
}

TEST(Jobs, RunRecordsTheResultAndItsProgress) {
  auto job = std::make_shared<Job>("a", "req", Clock::now() + 10s, [](const Progress& p) {
    p.report("half", 0.5);
    JobResult r;
    r.body = "mesh";
    return r;
  });
  EXPECT_EQ(job->snapshot().state, JobState::Queued);
  ASSERT_TRUE(job->start());
  job->run();
  const auto s = job->snapshot();
  EXPECT_EQ(s.state, JobState::Succeeded);
  EXPECT_EQ(s.fraction, 1.0);
  ASSERT_TRUE(job->result());
  EXPECT_EQ(job->result()->body, "mesh");
  EXPECT_TRUE(job->wait_until(Clock::now()));
}

TEST(Jobs, CancelDeadlineAndErrorsEndInTheRightStateWithAProblem) {
  int finished_calls = 0;
  auto cancelled = std::make_shared<Job>(
      "c", "r", Clock::now() + 10s, [](const Progress&) { return JobResult{}; },
      [&](const Job&, double) { ++finished_calls; });
  cancelled->cancel();
  EXPECT_FALSE(cancelled->start());
  EXPECT_EQ(cancelled->snapshot().state, JobState::Cancelled);
  EXPECT_EQ(cancelled->snapshot().error->status, 410);
  cancelled->finish_unrun(make_problem(500, "second finish is ignored"));
  EXPECT_EQ(cancelled->snapshot().error->status, 410);
  EXPECT_EQ(finished_calls, 1);

  auto late = std::make_shared<Job>("l", "r", Clock::now() - 1ms, [](const Progress&) { return JobResult{}; });
  EXPECT_FALSE(late->start());
  EXPECT_EQ(late->snapshot().error->status, 504);

  Job* self = nullptr;
  auto stopped = std::make_shared<Job>("s", "r", Clock::now() + 10s, [&](const Progress& p) {
    self->cancel();
    p.report("work", 0.1);  // throws Cancelled
    return JobResult{};
  });
  self = stopped.get();
  ASSERT_TRUE(stopped->start());
  stopped->run();
  EXPECT_EQ(stopped->snapshot().state, JobState::Cancelled);

  auto bad_input = std::make_shared<Job>("b", "r", Clock::now() + 10s, [](const Progress&) -> JobResult {
    throw Error(ErrorKind::Unusable, "mesh has no faces");
  });
  ASSERT_TRUE(bad_input->start());
  bad_input->run();
  EXPECT_EQ(bad_input->snapshot().state, JobState::Failed);
  EXPECT_EQ(bad_input->snapshot().error->status, 422);
  EXPECT_EQ(bad_input->snapshot().error->detail, "mesh has no faces");

  auto crash = std::make_shared<Job>("x", "r", Clock::now() + 10s, [](const Progress&) -> JobResult {
    throw std::runtime_error("internal detail that must not reach a client");
  });
  ASSERT_TRUE(crash->start());
  crash->run();
  EXPECT_EQ(crash->snapshot().error->status, 500);
  EXPECT_EQ(crash->snapshot().error->detail.find("internal detail"), std::string::npos);
}

TEST(JobStore, FinishedJobsExpireAfterTheirTtlAndRunningOnesStay) {
  JobStore store(0.05s);
  auto done = std::make_shared<Job>("done", "r", Clock::now() + 10s, [](const Progress&) { return JobResult{}; });
  auto waiting = std::make_shared<Job>("wait", "r", Clock::now() + 10s, [](const Progress&) { return JobResult{}; });
  store.add(done);
  store.add(waiting);
  ASSERT_TRUE(done->start());
  done->run();
  EXPECT_EQ(store.get("done"), done);
  std::this_thread::sleep_for(0.1s);
  EXPECT_EQ(store.sweep(), 1u);
  EXPECT_EQ(store.get("done"), nullptr);
  EXPECT_EQ(store.get("wait"), waiting);
  store.cancel_all();
  EXPECT_TRUE(waiting->cancel_requested());
  EXPECT_TRUE(store.remove("wait"));
  EXPECT_FALSE(store.remove("wait"));
  EXPECT_EQ(store.size(), 0u);
}

TEST(JobStore, IdsAre128RandomBitsInHex) {
  std::set<std::string> ids;
  for (int i = 0; i < 1000; ++i) {
    const std::string id = random_id();
    EXPECT_TRUE(std::regex_match(id, std::regex("[0-9a-f]{32}"))) << id;
    ids.insert(id);
  }
  EXPECT_EQ(ids.size(), 1000u);
}

TEST(WorkerPool, AFullQueueIsRefusedAtOnceAndDrainRunsWhatWasAdmitted) {
  std::atomic<bool> release{false};
  std::atomic<int> ran{0};
  const auto blocking = [&](const std::string& id) {
    return std::make_shared<Job>(id, "r", Clock::now() + 30s, [&](const Progress&) {
      while (!release) std::this_thread::sleep_for(1ms);
      ++ran;
      return JobResult{};
    });
  };
  WorkerPool pool(1, 1, 1);
  auto first = blocking("1"), second = blocking("2"), third = blocking("3");
  EXPECT_EQ(pool.submit(first), WorkerPool::Admission::Accepted);
  while (pool.busy() == 0) std::this_thread::sleep_for(1ms);  // the worker holds the first
  EXPECT_EQ(pool.submit(second), WorkerPool::Admission::Accepted);
  EXPECT_EQ(pool.queue_depth(), 1u);
  EXPECT_EQ(pool.submit(third), WorkerPool::Admission::QueueFull);
  release = true;
  pool.drain(10s);
  EXPECT_EQ(ran.load(), 2);
  EXPECT_EQ(second->snapshot().state, JobState::Succeeded);
  EXPECT_EQ(pool.submit(blocking("4")), WorkerPool::Admission::Draining);
}

// Fault injection: work that throws (a library's exception, out of memory, something that is not
// a std::exception at all) fails its own job with a problem; the worker takes the next job.
TEST(WorkerPool, AJobThatThrowsFailsAloneAndTheWorkerGoesOn) {
  WorkerPool pool(1, 1, 8);
  const auto job = [](const std::string& id, std::function<void()> fault) {
    return std::make_shared<Job>(id, "r", Clock::now() + 30s, [fault](const Progress&) {
      fault();
      JobResult r;
      r.body = "mesh";
      return r;
    });
  };
  const std::vector<std::shared_ptr<Job>> faulty{
      job("library", [] { throw std::logic_error("vector::_M_range_check"); }),
      job("memory", [] { throw std::bad_alloc(); }), job("not-std", [] { throw 42; })};
  for (const auto& j : faulty) ASSERT_EQ(pool.submit(j), WorkerPool::Admission::Accepted);
  const auto healthy = job("healthy", [] {});
  ASSERT_EQ(pool.submit(healthy), WorkerPool::Admission::Accepted);
  ASSERT_TRUE(healthy->wait_until(Clock::now() + 10s));
  EXPECT_EQ(healthy->snapshot().state, JobState::Succeeded);
  EXPECT_EQ(healthy->result()->body, "mesh");
  for (const auto& j : faulty) {
    ASSERT_TRUE(j->finished()) << j->id();
    EXPECT_EQ(j->snapshot().state, JobState::Failed) << j->id();
  }
  EXPECT_EQ(faulty[0]->snapshot().error->status, 500);
  EXPECT_EQ(faulty[1]->snapshot().error->status, 413);
  EXPECT_EQ(faulty[2]->snapshot().error->status, 500);
  pool.drain(1s);
}

}  // namespace
}  // namespace medmesh::server
