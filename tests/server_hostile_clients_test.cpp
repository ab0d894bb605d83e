// medmeshd against slow and greedy clients (reliability findings 3 and 4): connections that send
// their headers a byte at a time hold no HTTP thread and get 408 at the header deadline, header
// blocks over the cap get 431 before they are buffered, one address cannot open more than its
// share of connections (429), probes answer while every HTTP thread is taken, and the service
// answers normally afterwards.
#include "server_support.hpp"

namespace medmesh::test {
namespace {

// A loopback connection the test drives byte by byte.
class RawConnection {
 public:
  // receive_buffer > 0: a small socket receive buffer, so that a client that stops reading holds
  // the server's writes at once.
  explicit RawConnection(int port, int receive_buffer = 0) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    if (receive_buffer > 0) ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
    timeval tv{15, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~RawConnection() { ::close(fd_); }
  RawConnection(const RawConnection&) = delete;
  RawConnection& operator=(const RawConnection&) = delete;

  bool connected() const { return connected_; }
  bool send(const std::string& bytes) const {
    return ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(bytes.size());
  }
  RawResponse read_all() const { return read_raw_response(fd_); }
  std::size_t read_some(std::size_t n) const {
    std::string buffer(n, '\0');
    const ssize_t got = ::recv(fd_, buffer.data(), n, 0);
    return got > 0 ? static_cast<std::size_t>(got) : 0;
  }

 private:
  int fd_;
  bool connected_ = false;
};

void expect_problem(const RawResponse& r, int status, const std::string& detail_part) {
  EXPECT_EQ(r.status, status) << r.head;
  EXPECT_NE(r.head.find("Content-Type: application/problem+json"), std::string::npos) << r.head;
  const json body = json::parse(r.body, nullptr, false);
  ASSERT_TRUE(body.is_object()) << r.body;
  EXPECT_EQ(body.value("status", 0), status);
  EXPECT_NE(body.value("detail", std::string()).find(detail_part), std::string::npos) << r.body;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

const std::string& small_mesh() {
  static const std::string ply = as_string(io::write_mesh(staircase_sphere(6.0), io::MeshFormat::Ply));
  return ply;
}

TEST(ServerHostileClients, SlowHeadersHoldNoThreadAndMeetTheHeaderDeadline) {
  // Four HTTP threads: without the gate, four slow clients would already stop the service.
  Medmeshd server({"--models", tiny_models_dir().string(), "--workers", "1", "--threads-per-job", "1", "--queue", "1",
                   "--http-threads", "4", "--header-timeout-s", "3"});
  std::vector<std::unique_ptr<RawConnection>> slow;
  for (int i = 0; i < 64; ++i) {
    slow.push_back(std::make_unique<RawConnection>(server.port()));
    ASSERT_TRUE(slow.back()->connected());
    ASSERT_TRUE(slow.back()->send("GET /v1/models HTTP/1.1\r\nHost: x\r\nX-Slow: "));
  }
  const auto t0 = std::chrono::steady_clock::now();
  // While they dribble, probes and a real request are answered at once.
  for (int i = 0; i < 20; ++i) {
    for (auto& c : slow) c->send("a");
    const auto t = std::chrono::steady_clock::now();
    const auto r = server.client(5).Get("/healthz");
    ASSERT_TRUE(r) << i;
    EXPECT_EQ(r->status, 200);
    EXPECT_LT(seconds_since(t), 1.0) << i;
  }
  const auto optimized = server.client(30).Post("/v1/optimize", small_mesh(), "application/x-ply");
  ASSERT_TRUE(optimized);
  EXPECT_EQ(optimized->status, 200) << optimized->body;
  ASSERT_LT(seconds_since(t0), 3.0) << "the load phase outlasted the header deadline";

  // The deadline counts from the connection, not from the last byte: every slow client gets 408.
  for (auto& c : slow) c->send("b");
  for (auto& c : slow) expect_problem(c->read_all(), 408, "did not arrive within 3 s");
  EXPECT_LT(seconds_since(t0), 8.0);
  const auto metrics = server.client().Get("/metrics");
  EXPECT_NE(metrics->body.find("medmesh_rejected_total{reason=\"slow_headers\"} 64"), std::string::npos);
  EXPECT_EQ(server.client().Get("/v1/models")->status, 200);
}

TEST(ServerHostileClients, HeaderBlocksOverTheCapAre431BeforeTheyAreBuffered) {
  Medmeshd server({"--models", tiny_models_dir().string(), "--max-header-kb", "8"});
  // Many short lines: each is under httplib's per-line limit, together they are over the cap.
  std::string lines;
  while (lines.size() < 9 * 1024) lines += "X-Filler-" + std::to_string(lines.size()) + ": 0123456789abcdef\r\n";
  {
    RawConnection c(server.port());
    ASSERT_TRUE(c.send("GET /healthz HTTP/1.1\r\nHost: x\r\n" + lines));  // no end: the cap decides
    expect_problem(c.read_all(), 431, "exceed 8192 bytes");
  }
  {
    RawConnection c(server.port());
    ASSERT_TRUE(c.send("GET /healthz HTTP/1.1\r\nHost: x\r\n" + lines + "\r\n"));
    expect_problem(c.read_all(), 431, "exceed 8192 bytes");
  }
  // Just under the cap is a normal request.
  std::string fits;
  while (fits.size() < 7 * 1024) fits += "X-Filler-" + std::to_string(fits.size()) + ": 0123456789abcdef\r\n";
  const RawResponse ok = raw_exchange(server.port(), "GET /healthz HTTP/1.1\r\nHost: x\r\n" + fits + "\r\n");
  EXPECT_EQ(ok.status, 200) << ok.head;
  const auto metrics = server.client().Get("/metrics");
  EXPECT_NE(metrics->body.find("medmesh_rejected_total{reason=\"headers_too_large\"} 2"), std::string::npos);

  // Endless headers on four connections (the probe's 4 × 200 MB took 2.5 GB): the service reads
  // and drops them after the cap, so its memory does not follow them.
  const auto rss_kb = [&] {
    std::ifstream status("/proc/" + std::to_string(server.pid()) + "/status");
    for (std::string line; std::getline(status, line);)
      if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
    return 0L;
  };
  const long before = rss_kb();
  std::vector<std::future<void>> floods;
  for (int i = 0; i < 4; ++i)
    floods.push_back(std::async(std::launch::async, [&] {
      RawConnection c(server.port());
      c.send("GET /healthz HTTP/1.1\r\nHost: x\r\n");
      const std::string chunk = [&] {
        std::string s;
        while (s.size() < 1 << 20) s += lines;
        return s;
      }();
      for (int mb = 0; mb < 64 && c.send(chunk); ++mb) {}
    }));
  for (auto& f : floods) f.get();
  EXPECT_LT(rss_kb() - before, 16 * 1024) << "RSS grew from " << before << " kB";
  EXPECT_EQ(server.client().Get("/healthz")->status, 200);
}

TEST(ServerHostileClients, ConnectionsPerClientAddressAreCapped) {
  Medmeshd server(
      {"--models", tiny_models_dir().string(), "--max-connections-per-client", "5", "--header-timeout-s", "30"});
  std::vector<std::unique_ptr<RawConnection>> idle;
  for (int i = 0; i < 5; ++i) idle.push_back(std::make_unique<RawConnection>(server.port()));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  {
    RawConnection sixth(server.port());
    ASSERT_TRUE(sixth.send("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"));
    const RawResponse r = sixth.read_all();
    expect_problem(r, 429, "limit per client");
    EXPECT_NE(r.head.find("Retry-After: 1"), std::string::npos) << r.head;
  }
  idle.clear();  // their slots are released when the gate sees them close
  bool answered = false;
  for (int i = 0; i < 50 && !answered; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    answered = raw_exchange(server.port(), "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").status == 200;
  }
  EXPECT_TRUE(answered);
}

TEST(ServerHostileClients, ProbesAnswerWhileEveryHttpThreadHoldsASlowUpload) {
  // workers + queue + 2 = 4 HTTP threads, all taken by uploads that announce a body and trickle it.
  Medmeshd server({"--models", tiny_models_dir().string(), "--workers", "1", "--threads-per-job", "1", "--queue", "1",
                   "--http-threads", "4", "--read-timeout-s", "30"});
  std::vector<std::unique_ptr<RawConnection>> uploads;
  for (int i = 0; i < 4; ++i) {
    uploads.push_back(std::make_unique<RawConnection>(server.port()));
    ASSERT_TRUE(
        uploads.back()->send("POST /v1/optimize HTTP/1.1\r\nHost: x\r\nContent-Type: application/x-ply\r\n"
                             "Content-Length: 100000\r\n\r\nply\n"));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (const char* path : {"/healthz", "/readyz"}) {
    const auto t = std::chrono::steady_clock::now();
    const auto r = server.client(5).Get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 200) << path;
    EXPECT_LT(seconds_since(t), 1.0) << path;
  }
  uploads.clear();  // hang up mid-upload: the threads are free again
  const auto r = server.client(30).Post("/v1/optimize", small_mesh(), "application/x-ply");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
}

// Clients that stop reading a large result hold the HTTP threads writing to them (up to the write
// timeout); when they hang up mid-download every thread is free at once.
TEST(ServerHostileClients, ClientsThatHangUpMidDownloadFreeTheirThreadsAtOnce) {
  Medmeshd server({"--models", tiny_models_dir().string(), "--workers", "1", "--threads-per-job", "1", "--queue", "1",
                   "--http-threads", "4"});
  static const std::string big = as_string(io::write_mesh(staircase_sphere(70.0), io::MeshFormat::Ply));
  const auto job = server.client().Post("/v1/jobs?pipeline=cascade&stages=1&format=stl", big, "application/x-ply");
  ASSERT_EQ(job->status, 202) << job->body;
  const std::string id = json::parse(job->body)["id"];
  ASSERT_EQ(poll(server, id, finished)["state"], "succeeded");
  std::vector<std::unique_ptr<RawConnection>> downloads;
  for (int i = 0; i < 4; ++i) {
    downloads.push_back(std::make_unique<RawConnection>(server.port(), 4096));
    ASSERT_TRUE(downloads.back()->send("GET /v1/jobs/" + id + "/result HTTP/1.1\r\nHost: x\r\n\r\n"));
    ASSERT_GT(downloads.back()->read_some(1024), 0u);  // the download has begun; then nothing is read
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_FALSE(server.client(1).Get("/v1/models")) << "the stalled downloads were expected to hold every HTTP thread";
  downloads.clear();
  const auto t = std::chrono::steady_clock::now();
  std::vector<std::future<int>> next;
  for (int i = 0; i < 4; ++i)
    next.push_back(std::async(std::launch::async, [&] {
      const auto r = server.client(10).Get("/v1/models");
      return r ? r->status : 0;
    }));
  for (auto& f : next) EXPECT_EQ(f.get(), 200);
  EXPECT_LT(seconds_since(t), 3.0) << "threads waited for the write timeout instead of the hang-up";
}

TEST(ServerHostileClients, TokenComesFromAFileAndNeverFromTheCommandLineToo) {
  const auto dir = temp_dir() / "token-file";
  std::filesystem::create_directories(dir);
  { std::ofstream(dir / "token") << "s3cret-from-file\r\n"; }
  Medmeshd server({"--models", tiny_models_dir().string(), "--token-file", (dir / "token").string()});
  EXPECT_EQ(server.client().Get("/v1/models")->status, 401);
  const auto ok = server.client().Get("/v1/models", {{"Authorization", "Bearer s3cret-from-file"}});
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
  EXPECT_EQ(server.log().find("s3cret"), std::string::npos) << "the token was logged";

  Medmeshd both({"--models", tiny_models_dir().string(), "--token", "x", "--token-file", (dir / "token").string()},
                false);
  EXPECT_NE(both.wait_exit(30), 0);
  Medmeshd missing({"--models", tiny_models_dir().string(), "--token-file", (dir / "absent").string()}, false);
  EXPECT_NE(missing.wait_exit(30), 0);
  EXPECT_NE(missing.log().find("--token-file"), std::string::npos) << missing.log();
}

// --token-requests-per-min: a burst of that many uploads, then 429 with Retry-After; reads, and
// uploads refused before their body (a wrong token here), do not spend the allowance.
TEST(ServerHostileClients, ATokenIsHeldToItsUploadsPerMinute) {
  Medmeshd server({"--models", tiny_models_dir().string(), "--token", "s3cret", "--token-requests-per-min", "3"});
  const httplib::Headers auth{{"Authorization", "Bearer s3cret"}};
  const std::string body = as_string(io::write_mesh(staircase_sphere(5.0), io::MeshFormat::Ply));
  auto c = server.client();
  EXPECT_EQ(c.Post("/v1/optimize", {{"Authorization", "Bearer wrong"}}, body, "application/x-ply")->status, 401);
  for (int i = 0; i < 3; ++i) {
    const auto ok = c.Post("/v1/optimize", auth, body, "application/x-ply");
    ASSERT_TRUE(ok);
    ASSERT_EQ(ok->status, 200) << i << ": " << ok->body;
  }
  const auto limited = c.Post("/v1/jobs", auth, body, "application/x-ply");
  expect_problem(Contract(), limited, 429, "/v1/jobs", "POST");
  EXPECT_NE(limited->body.find("3 uploads per minute"), std::string::npos) << limited->body;
  const int retry = std::atoi(limited->get_header_value("Retry-After").c_str());
  EXPECT_GE(retry, 15);
  EXPECT_LE(retry, 20);
  EXPECT_EQ(c.Get("/v1/models", auth)->status, 200);
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

}  // namespace
}  // namespace medmesh::test
