#pragma once
// Helpers for the medmeshd integration tests: a real medmeshd process on a free loopback port,
// a tiny valid model, test inputs with known geometry, and a check of responses against
// proto/openapi.yaml (status listed for the operation, media type listed, JSON body valid for its
// schema). httplib.h comes last: its <resolv.h> breaks Eigen headers included after it.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <future>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <draco/compression/decode.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "medmesh/cascade/cascade_model.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/io/sandboxed_decode.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/volume_io.hpp"
#include "test_support.hpp"

#include <httplib.h>

namespace medmesh::test {

using json = nlohmann::json;

// A model whose single stage returns each facet's frame axis e1 (weights 0: every hidden unit is 1,
// output (1, 0, 0)), i.e. the smoothed descriptor normal: cheap, valid and deterministic.
inline std::filesystem::path write_tiny_model(const std::filesystem::path& dir, const std::string& name = "tiny") {
  cascade::CascadeModel m;
  m.name = name;
  m.description = "test model: regressed normal = the facet frame's first axis";
  const int dims = m.settings.descriptor.dims();
  regression::NormalRegressor stage;
  stage.centroids = Eigen::MatrixXd::Zero(1, dims);
  regression::RbfNetwork net;
  net.mean = Eigen::VectorXd::Zero(dims);
  net.scale = Eigen::VectorXd::Ones(dims);
  net.weights = Eigen::MatrixXd::Zero(1, dims);
  net.bias = Eigen::VectorXd::Zero(1);
  net.output = Eigen::MatrixXd(1, 3);
  net.output << 1.0, 0.0, 0.0;
  stage.networks.push_back(net);
  m.stages.push_back(stage);
  m.provenance = {{"purpose", "integration tests"}};
  std::filesystem::create_directories(dir);
  const auto path = dir / (name + ".mmodel.json");
  cascade::save_model_file(m, path);
  return path;
}

// A folder holding only the tiny model, written once per test process.
inline const std::filesystem::path& tiny_models_dir() {
  static const std::filesystem::path dir = [] {
    const auto d = temp_dir() / ("tiny-models-" + std::to_string(::getpid()));
    write_tiny_model(d);
    return d;
  }();
  return dir;
}

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline std::string as_string(const std::vector<std::uint8_t>& b) { return {b.begin(), b.end()}; }

inline std::span<const std::uint8_t> as_bytes(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

// A sphere mask on an anisotropic grid (1 × 1 × 2.5 mm slices) covering [0, extent) mm: a staircase
// surface with known volume.
inline MaskVolume sphere_mask(double radius_mm, std::int32_t label = 1, Vec3 centre = Vec3(20, 20, 20),
                              double extent_mm = 40) {
  MaskVolume v;
  const Vec3 spacing(1.0, 1.0, 2.5);
  v.dims = {static_cast<std::int64_t>(extent_mm), static_cast<std::int64_t>(extent_mm),
            static_cast<std::int64_t>(extent_mm / 2.5)};
  v.voxel_to_world = Eigen::Matrix4d::Identity();
  v.voxel_to_world.diagonal().head<3>() = spacing;
  v.frame = WorldFrame::RAS;
  v.labels.assign(v.num_voxels(), 0);
  for (std::int64_t k = 0; k < v.dims[2]; ++k)
    for (std::int64_t j = 0; j < v.dims[1]; ++j)
      for (std::int64_t i = 0; i < v.dims[0]; ++i) {
        const Vec3 p = Vec3(double(i), double(j), double(k)).cwiseProduct(spacing);
        if ((p - centre).norm() <= radius_mm) v.labels[v.index(i, j, k)] = label;
      }
  return v;
}

inline std::string nifti_bytes(const MaskVolume& v, const std::string& name = "mask.nii") {
  const auto path = temp_dir() / name;
  volume::write_nifti_file(v, path);
  return read_text(path);
}

// The staircase Marching Cubes surface of a sphere mask, as a mesh input.
inline Mesh staircase_sphere(double radius_mm) {
  const double c = std::max(20.0, radius_mm + 4);
  return volume::marching_cubes(sphere_mask(radius_mm, 1, Vec3(c, c, c), 2 * c));
}

inline Mesh decode_any(const std::string& body) {
  io::DecodeOptions in_process;
  in_process.sandboxed = false;
  return io::read_mesh(as_bytes(body), std::nullopt, {}, in_process);
}

// Largest distance from a vertex of `a` to the nearest vertex of `b` (brute force: small meshes).
inline double max_vertex_distance(const Mesh& a, const Mesh& b) {
  double worst = 0;
  for (Eigen::Index i = 0; i < a.vertices.rows(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < b.vertices.rows(); ++j)
      best = std::min(best, (a.vertices.row(i) - b.vertices.row(j)).squaredNorm());
    worst = std::max(worst, std::sqrt(best));
  }
  return worst;
}

// Per-vertex values of the Draco generic attribute whose metadata names it "label".
inline std::vector<std::int32_t> draco_labels(const std::string& body) {
  draco::DecoderBuffer buffer;
  buffer.Init(body.data(), body.size());
  auto decoded = draco::Decoder().DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) return {};
  const auto mesh = std::move(decoded).value();
  const int id = mesh->GetAttributeIdByMetadataEntry("name", "label");
  if (id < 0) return {};
  const draco::PointAttribute* att = mesh->attribute(id);
  std::vector<std::int32_t> out(mesh->num_points());
  for (draco::PointIndex p(0); p < mesh->num_points(); ++p) att->GetMappedValue(p, &out[p.value()]);
  return out;
}

// ---------------------------------------------------------------------------------------------
// medmeshd as a child process.

// A client writing a body the server refused early gets EPIPE, not a fatal SIGPIPE.
inline const bool sigpipe_ignored = [] { return ::signal(SIGPIPE, SIG_IGN) != SIG_ERR; }();

struct RawResponse {
  int status = 0;
  std::string head, body;
};

// Everything the server sends on `fd` until it closes (or the socket's receive timeout), split.
inline RawResponse read_raw_response(int fd) {
  std::string all;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) all.append(buf, static_cast<std::size_t>(n));
  RawResponse r;
  const auto split = all.find("\r\n\r\n");
  r.head = all.substr(0, split);
  if (split != std::string::npos) r.body = all.substr(split + 4);
  if (all.rfind("HTTP/1.1 ", 0) == 0) r.status = std::atoi(all.c_str() + 9);
  return r;
}

// Sends `request` as is over a new loopback connection and reads the answer until the server
// closes (one request per connection): for requests a client library would not send, and for
// answers that must come before the body is sent.
inline RawResponse raw_exchange(int port, const std::string& request) {
  RawResponse r;
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return ::close(fd), r;
  timeval tv{10, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  ::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  r = read_raw_response(fd);
  ::close(fd);
  return r;
}

// How the process is started beyond its flags, for fault injection.
struct LaunchFaults {
  std::vector<std::string> environment;  // NAME=VALUE entries added to (or replacing in) the test's
  std::optional<rlim_t> max_file_bytes;  // RLIMIT_FSIZE: writes past it fail with EFBIG (a full disk)
};

class Medmeshd {
 public:
  explicit Medmeshd(const std::vector<std::string>& args, bool wait_ready = true, const LaunchFaults& faults = {}) {
    static int counter = 0;
    const auto dir = temp_dir() / ("medmeshd-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::create_directories(dir);
    port_file_ = dir / "port";
    log_ = dir / "log.jsonl";
    std::vector<std::string> argv{MEDMESH_SERVER_PATH, "--host",           "127.0.0.1", "--port", "0",
                                  "--port-file",       port_file_.string()};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> cargs;
    for (auto& a : argv) cargs.push_back(a.data());
    cargs.push_back(nullptr);
    std::vector<std::string> env = faults.environment;
    for (char** e = environ; *e; ++e) {
      const std::string entry(*e);
      const auto name = entry.substr(0, entry.find('=') + 1);
      if (std::none_of(env.begin(), env.end(), [&](const std::string& f) { return f.rfind(name, 0) == 0; }))
        env.push_back(entry);
    }
    std::vector<char*> cenv;
    for (auto& e : env) cenv.push_back(e.data());
    cenv.push_back(nullptr);
    const int log_fd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    pid_ = ::fork();
    if (pid_ == 0) {
      // Only async-signal-safe calls until exec; the server dies with the test (no orphans).
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      ::dup2(log_fd, 1);
      ::dup2(log_fd, 2);
      if (faults.max_file_bytes) {
        ::signal(SIGXFSZ, SIG_IGN);  // kept across exec: a write past the limit fails instead of killing
        const rlimit limit{*faults.max_file_bytes, *faults.max_file_bytes};
        ::setrlimit(RLIMIT_FSIZE, &limit);
      }
      ::execve(cargs[0], cargs.data(), cenv.data());
      ::_exit(127);
    }
    ::close(log_fd);
    if (wait_ready) wait_for_port();
  }
  ~Medmeshd() {
    if (running()) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  Medmeshd(const Medmeshd&) = delete;
  Medmeshd& operator=(const Medmeshd&) = delete;

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string log() const { return read_text(log_); }

  httplib::Client client(int timeout_s = 120) const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(timeout_s, 0);
    c.set_write_timeout(timeout_s, 0);
    c.set_connection_timeout(5, 0);
    return c;
  }

  bool running() {
    if (pid_ <= 0 || exited_) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      exited_ = true;
      status_ = status;
      return false;
    }
    return true;
  }

  // Waits for the process to exit; returns its exit code, 128 + signal when killed, -1 on timeout.
  int wait_exit(double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (running()) {
      if (std::chrono::steady_clock::now() > until) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return WIFEXITED(status_) ? WEXITSTATUS(status_) : 128 + WTERMSIG(status_);
  }

  void signal(int sig) const { ::kill(pid_, sig); }

 private:
  void wait_for_port() {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < until && running()) {
      std::ifstream in(port_file_);
      if (in >> port_ && port_ > 0) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "medmeshd did not start; log:\n" << log();
  }

  pid_t pid_ = -1;
  int port_ = 0;
  bool exited_ = false;
  int status_ = 0;
  std::filesystem::path port_file_, log_;
};

// ---------------------------------------------------------------------------------------------
// proto/openapi.yaml as JSON (libyaml events), and a small JSON Schema check of responses.

inline json yaml_scalar(const yaml_event_t& e) {
  const std::string text(reinterpret_cast<const char*>(e.data.scalar.value), e.data.scalar.length);
  if (e.data.scalar.style != YAML_PLAIN_SCALAR_STYLE) return text;
  if (text == "true") return true;
  if (text == "false") return false;
  if (text == "null" || text == "~") return nullptr;
  static const std::regex integer("-?[0-9]+"), real("-?[0-9]*\\.[0-9]+([eE][-+]?[0-9]+)?");
  if (std::regex_match(text, integer)) return std::stoll(text);
  if (std::regex_match(text, real)) return std::stod(text);
  return text;
}

inline json load_yaml(const std::filesystem::path& path) {
  const std::string text = read_text(path);
  yaml_parser_t parser;
  yaml_parser_initialize(&parser);
  yaml_parser_set_input_string(&parser, reinterpret_cast<const unsigned char*>(text.data()), text.size());
  std::vector<json> stack;
  std::vector<std::optional<std::string>> keys;  // pending key per open mapping
  json root;
  const auto put = [&](json value) {
    if (stack.empty()) {
      root = std::move(value);
    } else if (stack.back().is_array()) {
      stack.back().push_back(std::move(value));
    } else if (!keys.back()) {
      keys.back() = value.is_string() ? value.get<std::string>() : value.dump();
    } else {
      stack.back()[*keys.back()] = std::move(value);
      keys.back().reset();
    }
  };
  for (bool done = false; !done;) {
    yaml_event_t e;
    if (!yaml_parser_parse(&parser, &e)) {
      ADD_FAILURE() << "YAML error in " << path << ": " << parser.problem;
      break;
    }
    switch (e.type) {
      case YAML_SCALAR_EVENT: put(yaml_scalar(e)); break;
      case YAML_SEQUENCE_START_EVENT:
        stack.push_back(json::array());
        keys.emplace_back();
        break;
      case YAML_MAPPING_START_EVENT:
        stack.push_back(json::object());
        keys.emplace_back();
        break;
      case YAML_SEQUENCE_END_EVENT:
      case YAML_MAPPING_END_EVENT: {
        json v = std::move(stack.back());
        stack.pop_back();
        keys.pop_back();
        put(std::move(v));
        break;
      }
      case YAML_STREAM_END_EVENT: done = true; break;
      default: break;
    }
    yaml_event_delete(&e);
  }
  yaml_parser_delete(&parser);
  return root;
}

class Contract {
 public:
  Contract() : spec_(load_yaml(std::filesystem::path(MEDMESH_SOURCE_DIR) / "proto/openapi.yaml")) {}
  const json& spec() const { return spec_; }

  // Checks one response of `method` on the path template `route` against the spec.
  void check(const std::string& method, const std::string& route, const httplib::Result& res) const {
    ASSERT_TRUE(res) << method << ' ' << route << ": no response";
    std::string m = method;
    for (char& c : m) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const json* op = find(spec_, {"paths", route, m});
    ASSERT_NE(op, nullptr) << method << ' ' << route << " is not in proto/openapi.yaml";
    const json* response = find(*op, {"responses", std::to_string(res->status)});
    ASSERT_NE(response, nullptr) << method << ' ' << route << " answered " << res->status
                                 << ", which proto/openapi.yaml does not list; body: " << res->body;
    response = &resolve(*response);
    EXPECT_TRUE(res->has_header("X-Request-Id")) << method << ' ' << route;
    if (!response->contains("content")) return;
    std::string type = res->get_header_value("Content-Type");
    type = type.substr(0, type.find(';'));
    const json& content = (*response)["content"];
    ASSERT_TRUE(content.contains(type)) << method << ' ' << route << ' ' << res->status << ": media type " << type
                                        << " not in the spec";
    if (type.find("json") == std::string::npos || !content[type].contains("schema")) return;
    const json body = json::parse(res->body, nullptr, false);
    ASSERT_FALSE(body.is_discarded()) << "not JSON: " << res->body;
    std::vector<std::string> errors;
    validate(content[type]["schema"], body, "$", errors);
    for (const auto& e : errors) ADD_FAILURE() << method << ' ' << route << ' ' << res->status << ": " << e;
  }

 private:
  static const json* find(const json& j, std::initializer_list<std::string> path) {
    const json* at = &j;
    for (const auto& k : path) {
      if (!at->is_object() || !at->contains(k)) return nullptr;
      at = &(*at)[k];
    }
    return at;
  }

  const json& resolve(const json& j) const {
    if (!j.is_object() || !j.contains("$ref")) return j;
    std::string ref = j["$ref"].get<std::string>().substr(2);  // "#/components/..."
    const json* at = &spec_;
    for (std::size_t start = 0; start <= ref.size();) {
      const std::size_t slash = std::min(ref.find('/', start), ref.size());
      at = &(*at)[ref.substr(start, slash - start)];
      start = slash + 1;
    }
    return resolve(*at);
  }

  static bool has_type(const json& value, const std::string& t) {
    if (t == "null") return value.is_null();
    if (t == "object") return value.is_object();
    if (t == "array") return value.is_array();
    if (t == "string") return value.is_string();
    if (t == "boolean") return value.is_boolean();
    if (t == "integer")
      return value.is_number_integer() || (value.is_number() && value.get<double>() == std::floor(value.get<double>()));
    if (t == "number") return value.is_number();
    return false;
  }

  void validate(const json& schema_in, const json& value, const std::string& where,
                std::vector<std::string>& errors) const {
    const json& schema = resolve(schema_in);
    if (schema.contains("oneOf")) {
      int matches = 0;
      for (const auto& s : schema["oneOf"]) {
        std::vector<std::string> e;
        validate(s, value, where, e);
        matches += e.empty();
      }
      if (matches != 1) errors.push_back(where + ": matches " + std::to_string(matches) + " oneOf branches");
      return;
    }
    if (schema.contains("type")) {
      const json& t = schema["type"];
      bool ok = false;
      for (const auto& name : t.is_array() ? t : json::array({t})) ok = ok || has_type(value, name.get<std::string>());
      if (!ok) return errors.push_back(where + ": " + value.dump() + " is not of type " + t.dump());
    }
    if (schema.contains("const") && schema["const"] != value)
      errors.push_back(where + ": " + value.dump() + " != const " + schema["const"].dump());
    if (schema.contains("enum") &&
        std::find(schema["enum"].begin(), schema["enum"].end(), value) == schema["enum"].end())
      errors.push_back(where + ": " + value.dump() + " not in enum " + schema["enum"].dump());
    if (value.is_number()) {
      if (schema.contains("minimum") && value.get<double>() < schema["minimum"].get<double>())
        errors.push_back(where + ": below minimum");
      if (schema.contains("maximum") && value.get<double>() > schema["maximum"].get<double>())
        errors.push_back(where + ": above maximum");
    }
    if (value.is_string() && schema.contains("pattern") &&
        !std::regex_search(value.get<std::string>(), std::regex(schema["pattern"].get<std::string>())))
      errors.push_back(where + ": '" + value.get<std::string>() + "' does not match " +
                       schema["pattern"].get<std::string>());
    if (value.is_object()) {
      if (schema.contains("required"))
        for (const auto& r : schema["required"])
          if (!value.contains(r.get<std::string>())) errors.push_back(where + ": missing required " + r.dump());
      if (schema.contains("properties"))
        for (const auto& [k, s] : schema["properties"].items())
          if (value.contains(k)) validate(s, value[k], where + "." + k, errors);
    }
    if (value.is_array() && schema.contains("items"))
      for (std::size_t i = 0; i < value.size(); ++i)
        validate(schema["items"], value[i], where + "[" + std::to_string(i) + "]", errors);
  }

  json spec_;
};

// ---------------------------------------------------------------------------------------------
// Shared checks of responses and jobs.

// An error answer: problem+json with the status, request id and a detail, listed in the contract
// for `method route` (skipped when route is empty).
inline void expect_problem(const Contract& contract, const httplib::Result& res, int status, const std::string& route,
                           const std::string& method) {
  ASSERT_TRUE(res) << "no response where " << status << " was expected (" << method << " " << route
                   << "): " << httplib::to_string(res.error());
  EXPECT_EQ(res->status, status) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json");
  const json body = json::parse(res->body, nullptr, false);
  ASSERT_TRUE(body.is_object()) << res->body;
  EXPECT_EQ(body.value("status", 0), status);
  EXPECT_EQ(body.value("request_id", ""), res->get_header_value("X-Request-Id"));
  EXPECT_FALSE(body.value("detail", "").empty());
  EXPECT_NE(body.value("type", "").find("https://medmesh.dev/problems/"), std::string::npos);
  if (!route.empty()) contract.check(method, route, res);
}

inline json get_json(Medmeshd& server, const std::string& path, int* status = nullptr) {
  const auto r = server.client().Get(path.c_str());
  if (!r) return nullptr;
  if (status) *status = r->status;
  return json::parse(r->body, nullptr, false);
}

// Polls a job until `done` says so or timeout; returns the last state seen.
inline json poll(Medmeshd& server, const std::string& id, const std::function<bool(const json&)>& done,
                 double timeout_s = 60) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  json j;
  while (std::chrono::steady_clock::now() < until) {
    j = get_json(server, "/v1/jobs/" + id);
    if (done(j)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return j;
}

inline bool finished(const json& j) {
  const std::string s = j.value("state", "");
  return s == "succeeded" || s == "failed" || s == "cancelled";
}

}  // namespace medmesh::test
