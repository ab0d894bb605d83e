#pragma once
// The front door between accept() and the HTTP threads. cpp-httplib gives each connection a thread
// that blocks reading the request line and headers, so clients that send headers slowly (slowloris)
// or endlessly would hold every thread (docs/architecture.md, "HTTP framing"). The gate waits for
// each connection's whole header block on one epoll thread (peeking, never consuming, so httplib
// still parses the request) and hands a connection to a thread only once the block is complete.
// It also enforces the header deadline, the header-size cap and the connections per client
// address, and sends probes (/healthz, /readyz) to a lane of their own. Written against epoll
// directly: no Debian event library fits under httplib's blocking-socket model.
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

namespace medmesh::server {

struct ConnectionGateLimits {
  double header_timeout_s = 10;          // request line + headers must arrive within this time
  std::size_t max_header_bytes = 32768;  // request line + headers; beyond it: 431
  int max_connections_per_client = 256;  // open connections (waiting or served) per peer address
  int max_waiting_connections = 512;     // connections whose headers have not arrived yet
};

// One client address's share of connections; released when the connection is closed.
class ClientSlot;

class ConnectionGate {
 public:
  // Where a connection goes once its header block is complete. Runs on the gate thread: it must
  // only queue the connection (the callee owns fd and closes it when done).
  using Dispatch = std::function<void(int fd, bool probe, std::shared_ptr<ClientSlot> slot)>;
  // The bytes of a complete HTTP response refusing a connection (status and problem detail).
  using Render = std::function<std::string(int status, const std::string& detail)>;
  // Called once per refused connection, on the gate or the accepting thread.
  using OnRefused = std::function<void(int status, const std::string& reason, const std::string& remote)>;

  ConnectionGate(ConnectionGateLimits limits, Dispatch dispatch, Render render, OnRefused on_refused);
  ~ConnectionGate();
  ConnectionGate(const ConnectionGate&) = delete;
  ConnectionGate& operator=(const ConnectionGate&) = delete;

  // Takes ownership of an accepted, blocking socket. Thread-safe; never blocks.
  void admit(int fd);
  // Closes every connection still waiting for its headers and stops the gate thread.
  void stop();

  // Connections waiting for their headers (a gauge for /metrics and tests).
  int waiting() const;

 private:
  struct Connection;
  struct Incoming {
    int fd;
    std::shared_ptr<ClientSlot> slot;
    int refuse_status;  // 0: read its headers; else answer this status at once
    std::string refuse_detail;
  };

  void run();
  void take_incoming();
  void on_readable(int fd);
  void refuse(int fd, int status, const std::string& detail, const std::string& reason);
  void close_connection(int fd);
  void expire(std::chrono::steady_clock::time_point now);

  const ConnectionGateLimits limits_;
  Dispatch dispatch_;
  Render render_;
  OnRefused on_refused_;
  int epoll_fd_ = -1;
  int wake_fd_ = -1;

  mutable std::mutex mutex_;
  std::vector<Incoming> incoming_;
  std::unordered_map<std::string, int> per_client_;  // shared with ClientSlot's release
  int waiting_ = 0;
  bool stopping_ = false;

  std::unordered_map<int, std::unique_ptr<Connection>> connections_;  // gate thread only
  std::vector<char> peek_buffer_;
  std::thread thread_;

  friend class ClientSlot;
};

class ClientSlot {
 public:
  ClientSlot(ConnectionGate& gate, std::string address) : gate_(gate), address_(std::move(address)) {}
  ~ClientSlot();
  const std::string& address() const { return address_; }

 private:
  ConnectionGate& gate_;
  std::string address_;
};

// Where the header block of `bytes` ends (just past its empty line), or npos while incomplete.
// Lines end in CRLF or a bare LF, as httplib reads them.
std::size_t header_block_end(const char* bytes, std::size_t size);

// True when the request line asks for one of the probe paths.
bool is_probe_request(const char* bytes, std::size_t size);

}  // namespace medmesh::server
