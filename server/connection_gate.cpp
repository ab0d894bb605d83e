#include "connection_gate.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string_view>

#include "medmesh/error.hpp"

namespace medmesh::server {

using Clock = std::chrono::steady_clock;

namespace {

// A refused connection is kept this long to read what the client still sends: closing a socket
// with unread bytes resets it, and the client would never see the answer.
constexpr auto kLingerAfterRefusal = std::chrono::seconds(2);

std::string peer_address(int fd) {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  if (::getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return "unknown";
  char text[INET6_ADDRSTRLEN] = {};
  if (addr.ss_family == AF_INET)
    ::inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(&addr)->sin_addr, text, sizeof text);
  else if (addr.ss_family == AF_INET6)
    ::inet_ntop(AF_INET6, &reinterpret_cast<sockaddr_in6*>(&addr)->sin6_addr, text, sizeof text);
  else
    return "local";
  return text;
}

std::string seconds_text(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%g s", s);
  return text;
}

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

std::size_t header_block_end(const char* bytes, std::size_t size) {
  // The block ends at the first line that is empty ("\r\n" or "\n" right after a line end).
  for (std::size_t i = 0; i < size; ++i) {
    if (bytes[i] != '\n') continue;
    if (i + 1 < size && bytes[i + 1] == '\n') return i + 2;
    if (i + 2 < size && bytes[i + 1] == '\r' && bytes[i + 2] == '\n') return i + 3;
  }
  return std::string_view::npos;
}

bool is_probe_request(const char* bytes, std::size_t size) {
  const std::string_view line(bytes, std::min(size, std::string_view(bytes, size).find_first_of("\r\n")));
  for (const std::string_view method : {"GET ", "HEAD "}) {
    if (line.substr(0, method.size()) != method) continue;
    const std::string_view target = line.substr(method.size());
    for (const std::string_view path : {"/healthz", "/readyz"})
      if (target.substr(0, path.size()) == path &&
          (target.size() == path.size() || target[path.size()] == ' ' || target[path.size()] == '?'))
        return true;
  }
  return false;
}

struct ConnectionGate::Connection {
  std::shared_ptr<ClientSlot> slot;
  Clock::time_point deadline;
  bool refused = false;  // answered; reading and discarding until the client closes
};

ClientSlot::~ClientSlot() {
  std::lock_guard lock(gate_.mutex_);
  if (const auto it = gate_.per_client_.find(address_); it != gate_.per_client_.end() && --it->second <= 0)
    gate_.per_client_.erase(it);
}

ConnectionGate::ConnectionGate(ConnectionGateLimits limits, Dispatch dispatch, Render render, OnRefused on_refused)
    : limits_(limits),
      dispatch_(std::move(dispatch)),
      render_(std::move(render)),
      on_refused_(std::move(on_refused)),
      peek_buffer_(limits.max_header_bytes + 1) {
  epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (epoll_fd_ < 0 || wake_fd_ < 0) throw Error(ErrorKind::Internal, "cannot create the connection gate's epoll set");
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = wake_fd_;
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, wake_fd_, &ev);
  thread_ = std::thread([this] { run(); });
}

ConnectionGate::~ConnectionGate() {
  stop();
  for (const Incoming& in : incoming_) ::close(in.fd);  // admitted after the thread ended
  incoming_.clear();
  ::close(wake_fd_);
  ::close(epoll_fd_);
}

void ConnectionGate::admit(int fd) {
  const std::string address = peer_address(fd);
  Incoming in{fd, std::make_shared<ClientSlot>(*this, address), 0, {}};
  {
    std::lock_guard lock(mutex_);
    int& open = per_client_[address];
    if (stopping_) {
      in.refuse_status = 503;
      in.refuse_detail = "the service is shutting down";
    } else if (waiting_ >= limits_.max_waiting_connections) {
      in.refuse_status = 503;
      in.refuse_detail = "too many connections are waiting to send their headers; retry later";
    } else if (open >= limits_.max_connections_per_client) {
      in.refuse_status = 429;
      in.refuse_detail = "this client address already holds " + std::to_string(open) +
                         " connections, the limit per client; retry when some have finished";
    }
    ++open;  // released by the slot, whatever happens to the connection
    if (in.refuse_status == 0) ++waiting_;
    incoming_.push_back(std::move(in));
  }
  const std::uint64_t one = 1;
  [[maybe_unused]] const auto n = ::write(wake_fd_, &one, sizeof one);
}

void ConnectionGate::stop() {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && !thread_.joinable()) return;
    stopping_ = true;
  }
  const std::uint64_t one = 1;
  [[maybe_unused]] const auto n = ::write(wake_fd_, &one, sizeof one);
  if (thread_.joinable()) thread_.join();
}

int ConnectionGate::waiting() const {
  std::lock_guard lock(mutex_);
  return waiting_;
}

void ConnectionGate::run() {
  std::vector<epoll_event> events(64);
  for (;;) {
    take_incoming();
    {
      std::lock_guard lock(mutex_);
      if (stopping_ && incoming_.empty()) break;
    }
    // Wake at the earliest deadline, and at least every 250 ms.
    auto next = Clock::now() + std::chrono::milliseconds(250);
    for (const auto& [fd, c] : connections_) next = std::min(next, c->deadline);
    const auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(next - Clock::now()).count();
    const int n = ::epoll_wait(epoll_fd_, events.data(), static_cast<int>(events.size()),
                               static_cast<int>(std::clamp<long long>(wait_ms + 1, 0, 250)));
    for (int i = 0; i < n; ++i) {
      if (events[static_cast<std::size_t>(i)].data.fd == wake_fd_) {
        std::uint64_t count;
        [[maybe_unused]] const auto r = ::read(wake_fd_, &count, sizeof count);
        continue;
      }
      on_readable(events[static_cast<std::size_t>(i)].data.fd);
    }
    expire(Clock::now());
  }
  // Stopped: nobody will serve the connections still waiting for their headers.
  std::vector<int> open;
  for (const auto& [fd, c] : connections_) open.push_back(fd);
  for (const int fd : open) close_connection(fd);
}

void ConnectionGate::take_incoming() {
  std::vector<Incoming> batch;
  {
    std::lock_guard lock(mutex_);
    batch.swap(incoming_);
  }
  for (Incoming& in : batch) {
    auto c = std::make_unique<Connection>();
    c->slot = std::move(in.slot);
    c->deadline = Clock::now() + seconds(limits_.header_timeout_s);
    const int fd = in.fd;
    connections_[fd] = std::move(c);
    // Edge-triggered: peeking leaves the bytes queued, so a level trigger would fire again at once;
    // an edge comes with every new segment.
    epoll_event ev{};
    ev.events = EPOLLIN | EPOLLRDHUP | EPOLLET;
    ev.data.fd = fd;
    if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0) {
      if (in.refuse_status == 0) {
        std::lock_guard lock(mutex_);
        --waiting_;
      }
      connections_.erase(fd);
      ::close(fd);
      continue;
    }
    if (in.refuse_status != 0) {
      connections_[fd]->refused = true;  // not counted as waiting
      refuse(fd, in.refuse_status, in.refuse_detail,
             in.refuse_status == 429 ? "client_connections" : "waiting_connections");
    } else {
      on_readable(fd);  // the headers may all be here already
    }
  }
}

void ConnectionGate::on_readable(int fd) {
  const auto it = connections_.find(fd);
  if (it == connections_.end()) return;
  Connection& c = *it->second;
  if (c.refused) {  // discard until the client closes or the linger time ends
    for (;;) {
      const ssize_t n = ::recv(fd, peek_buffer_.data(), peek_buffer_.size(), MSG_DONTWAIT);
      if (n > 0) continue;
      if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) close_connection(fd);
      return;
    }
  }
  const ssize_t n = ::recv(fd, peek_buffer_.data(), peek_buffer_.size(), MSG_PEEK | MSG_DONTWAIT);
  if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
    close_connection(fd);  // the client went away before finishing its headers
    return;
  }
  if (n < 0) return;
  const auto size = static_cast<std::size_t>(n);
  if (header_block_end(peek_buffer_.data(), size) != std::string_view::npos) {
    const bool probe = is_probe_request(peek_buffer_.data(), size);
    std::shared_ptr<ClientSlot> slot = std::move(c.slot);
    ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
    connections_.erase(it);
    {
      std::lock_guard lock(mutex_);
      --waiting_;
    }
    dispatch_(fd, probe, std::move(slot));
    return;
  }
  if (size > limits_.max_header_bytes)
    refuse(fd, 431, "the request line and headers exceed " + std::to_string(limits_.max_header_bytes) + " bytes",
           "headers_too_large");
}

void ConnectionGate::refuse(int fd, int status, const std::string& detail, const std::string& reason) {
  Connection& c = *connections_.at(fd);
  if (!c.refused) {
    c.refused = true;
    std::lock_guard lock(mutex_);
    --waiting_;
  }
  c.deadline = Clock::now() + kLingerAfterRefusal;
  const std::string response = render_(status, detail);
  // Best effort: a refusal fits in the socket's send buffer; a client that does not read loses it.
  [[maybe_unused]] const auto sent = ::send(fd, response.data(), response.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  ::shutdown(fd, SHUT_WR);
  on_refused_(status, reason, c.slot ? c.slot->address() : std::string("unknown"));
  on_readable(fd);
}

void ConnectionGate::close_connection(int fd) {
  const auto it = connections_.find(fd);
  if (it == connections_.end()) return;
  if (!it->second->refused) {
    std::lock_guard lock(mutex_);
    --waiting_;
  }
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
  ::close(fd);
  connections_.erase(it);  // releases the client slot
}

void ConnectionGate::expire(Clock::time_point now) {
  std::vector<int> late;
  for (const auto& [fd, c] : connections_)
    if (c->deadline <= now) late.push_back(fd);
  for (const int fd : late) {
    const auto it = connections_.find(fd);
    if (it == connections_.end()) continue;
    if (it->second->refused)
      close_connection(fd);
    else
      refuse(fd, 408, "the request line and headers did not arrive within " + seconds_text(limits_.header_timeout_s),
             "slow_headers");
  }
}

}  // namespace medmesh::server
