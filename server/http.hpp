#pragma once
// The service's own request/response/route types. Handlers see only these; http_server.cpp is the
// one adapter that talks to cpp-httplib (its <resolv.h> breaks Eigen, and its API drifts between
// versions: docs/architecture.md, "Third-party libraries").
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <vector>

namespace medmesh::server {

struct CaseInsensitiveLess {
  bool operator()(const std::string& a, const std::string& b) const;
};
using HeaderMap = std::multimap<std::string, std::string, CaseInsensitiveLess>;
using QueryMap = std::multimap<std::string, std::string>;

// One uploaded body, already read under the route's byte limit. For multipart requests this is
// the `file` part; content_type and filename then come from that part.
struct Upload {
  std::shared_ptr<const std::string> body;  // shared with the job that processes it (no copy)
  std::string content_type;                 // media type without parameters, lower case; "" when absent
  std::string filename;                     // multipart only
  bool multipart = false;

  const std::string& bytes() const { return *body; }
};

struct HttpRequest {
  std::string method;
  std::string path;
  std::string route;  // the matched route's template, e.g. /v1/jobs/{id}
  std::vector<std::string> path_params;
  HeaderMap headers;
  QueryMap query;
  std::optional<Upload> upload;  // routes declared with a body only
  std::string request_id;
  std::chrono::steady_clock::time_point received;

  std::optional<std::string> header(const std::string& name) const;
  std::optional<std::string> query_value(const std::string& name) const;
};

struct HttpResponse {
  int status = 200;
  HeaderMap headers;
  std::string content_type = "application/json";
  std::string body;

  void set_header(const std::string& name, const std::string& value);
};

using Handler = std::function<void(const HttpRequest&, HttpResponse&)>;

struct Route {
  std::string method;  // GET, POST, DELETE
  std::string path;    // template with {name} segments; {name} matches [A-Za-z0-9._-]+
  Handler handler;
  bool reads_body = false;         // POST uploads: the adapter reads the body under the limits
  bool protected_by_token = true;  // /v1/* need the bearer token when one is configured
};

class Router {
 public:
  void add(Route route);

  struct Match {
    const Route* route = nullptr;  // null: no route for this path and method
    std::vector<std::string> params;
    std::vector<std::string> allowed;  // methods the path supports (for 405 and Allow)
  };
  Match match(const std::string& method, const std::string& path) const;

 private:
  struct Entry {
    Route route;
    std::regex pattern;
  };
  std::vector<Entry> entries_;
};

}  // namespace medmesh::server
