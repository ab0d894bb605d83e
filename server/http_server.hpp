#pragma once
// The cpp-httplib adapter: the only file that includes httplib.h. It hardens 0.11.4 as
// docs/architecture.md ("HTTP framing") lists: the connection gate before any thread, chunked and
// compressed bodies refused, sizes checked before a body is read, bodies read through a counting
// receiver with a total deadline, one request per connection, an explicit pool, an exception
// handler, the socket's peer address instead of REMOTE_ADDR headers; every request becomes an
// HttpRequest for the Router.
#include <functional>
#include <memory>

#include "http.hpp"
#include "service.hpp"

namespace medmesh::server {

class HttpServer {
 public:
  HttpServer(Service& service, Router router);
  ~HttpServer();

  // Binds host:port (port 0: any free port) and returns the port; throws Error(Internal).
  int bind();
  // Serves until stop(); returns when the listener is closed and in-flight requests are answered.
  void serve();
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace medmesh::server
