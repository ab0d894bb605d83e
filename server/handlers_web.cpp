// The web viewer (docs/viewer.md): GET / is web/index.html, GET /web/{file} the page's own
// files, GET /vendor/three/… the parts of web/node_modules/three it imports (build/, examples/jsm/),
// so nothing is loaded from the internet. Files are confined to their folder after canonicalisation
// and served only with an allow-listed extension; the page carries the viewer's CSP with its import
// map's hash.
#include <fstream>
#include <sstream>

#include "medmesh/byte_encoding.hpp"

#include "problem.hpp"
#include "service.hpp"

namespace medmesh::server {
namespace {

namespace fs = std::filesystem;

// examples/jsm/libs/draco/gltf/draco_decoder.wasm is the deepest file three's loaders fetch.
constexpr int kMaxVendorDepth = 6;
constexpr std::uintmax_t kMaxFileBytes = 32u << 20;
constexpr const char* kInstallHint =
    "run `npm ci --prefix web` in the source tree (or reinstall medmesh), or point --web-root / MEDMESHD_WEB_ROOT "
    "at a folder holding index.html and node_modules/three";

struct StaticType {
  const char* extension;
  const char* media_type;
};
constexpr StaticType kStaticTypes[] = {
    {".html", "text/html; charset=utf-8"},
    {".js", "text/javascript; charset=utf-8"},
    {".mjs", "text/javascript; charset=utf-8"},
    {".css", "text/css; charset=utf-8"},
    {".wasm", "application/wasm"},
    {".json", "application/json"},
};

const char* static_type(const fs::path& file) {
  const std::string ext = file.extension().string();
  for (const StaticType& t : kStaticTypes)
    if (ext == t.extension) return t.media_type;
  return nullptr;
}

// `base`/`segments` as a regular file inside `base` after resolving symbolic links and dot
// segments, or nullopt. Segments starting with '.' (.., dotfiles) are refused before any lookup.
std::optional<fs::path> confined_file(const fs::path& base, const std::vector<std::string>& segments) {
  fs::path relative;
  for (const std::string& s : segments) {
    if (s.empty() || s.front() == '.' || s.find_first_of("/\\") != std::string::npos) return std::nullopt;
    relative /= s;
  }
  std::error_code ec;
  const fs::path root = fs::canonical(base, ec);
  if (ec) return std::nullopt;
  const fs::path file = fs::canonical(root / relative, ec);
  if (ec || !fs::is_regular_file(file, ec)) return std::nullopt;
  const auto [r, f] = std::mismatch(root.begin(), root.end(), file.begin(), file.end());
  if (r != root.end() || f == file.end()) return std::nullopt;
  return file;
}

std::optional<std::string> read_file(const fs::path& file) {
  std::error_code ec;
  const auto size = fs::file_size(file, ec);
  if (ec || size > kMaxFileBytes) return std::nullopt;
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in && !in.eof()) return std::nullopt;
  return text.str();
}

bool etag_matches(const std::optional<std::string>& if_none_match, const std::string& tag) {
  if (!if_none_match) return false;
  if (*if_none_match == "*") return true;
  std::istringstream list(*if_none_match);
  for (std::string item; std::getline(list, item, ',');) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item.rfind("W/", 0) == 0) item.erase(0, 2);
    if (item == tag) return true;
  }
  return false;
}

void not_found(const HttpRequest& request, HttpResponse& response) {
  write_problem(response, make_problem(404, "no viewer file at this path"), request.request_id, request.path);
}

void viewer_missing(const HttpRequest& request, HttpResponse& response, const std::string& what) {
  Problem p = make_problem(503, what + "; " + kInstallHint);
  p.slug = "web-viewer-missing";
  p.title = "Web viewer not installed";
  write_problem(response, p, request.request_id, request.path);
}

// Revalidated on every load (no-cache): `npm ci` may put other bytes behind the same URL.
void send_file(const HttpRequest& request, HttpResponse& response, std::string body, const char* type) {
  const std::string tag = etag(body);
  response.set_header("ETag", tag);
  response.set_header("Cache-Control", "no-cache");
  if (etag_matches(request.header("If-None-Match"), tag)) {
    response.status = 304;
    response.content_type.clear();
    return;
  }
  response.status = 200;
  response.content_type = type;
  response.body = std::move(body);
}

void serve_under(const fs::path& base, const HttpRequest& request, HttpResponse& response) {
  const auto file = confined_file(base, request.path_params);
  const char* type = file ? static_type(*file) : nullptr;
  const auto body = type ? read_file(*file) : std::nullopt;
  if (!body) return not_found(request, response);
  send_file(request, response, *body, type);
}

// 'sha256-…' of the text of the page's inline <script type="importmap"> (browsers refuse external
// import maps, so script-src must name this one inline script), or "" when the page has none.
std::string import_map_hash(const std::string& html) {
  static constexpr std::string_view open = "<script type=\"importmap\">";
  const auto start = html.find(open);
  if (start == std::string::npos) return "";
  const auto body = start + open.size();
  const auto end = html.find("</script>", body);
  if (end == std::string::npos) return "";
  return "'sha256-" + to_base64(sha256_digest(std::string_view(html).substr(body, end - body))) + "'";
}

// The minimum three's DRACOLoader needs (docs/architecture.md, "Third-party libraries"): WebAssembly
// compilation ('wasm-unsafe-eval') and a worker built from a Blob URL; everything else same-origin or off.
std::string page_policy(const std::string& import_map, const std::vector<std::string>& api_origins) {
  std::string connect = "'self'";
  for (const std::string& o : api_origins) connect += " " + o;
  return "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'" + (import_map.empty() ? "" : " " + import_map) +
         "; worker-src blob:; connect-src " + connect +
         "; img-src 'self' blob: data:; style-src 'self'; object-src 'none'; base-uri 'none'; form-action 'none'; "
         "frame-ancestors 'none'";
}

}  // namespace

void register_web_routes(Router& router, Service& service) {
  const std::optional<fs::path> root = service.config.web_root;
  const std::vector<std::string> api_origins = service.config.web_api_origins;

  router.add({"GET", "/",
              [root, api_origins](const HttpRequest& request, HttpResponse& response) {
                if (!root) return viewer_missing(request, response, "no web root was found beside medmeshd");
                const auto page = read_file(*root / "index.html");
                if (!page) return viewer_missing(request, response, "no index.html in " + root->string());
                std::error_code ec;
                if (!fs::is_regular_file(*root / "node_modules/three/build/three.module.js", ec))
                  return viewer_missing(request, response,
                                        "three.js is missing from " + (*root / "node_modules/three").string());
                response.set_header("Content-Security-Policy", page_policy(import_map_hash(*page), api_origins));
                response.set_header("Referrer-Policy", "no-referrer");
                send_file(request, response, *page, "text/html; charset=utf-8");
              },
              false, /*protected_by_token=*/false});

  // The page's own files; node_modules is a folder, so one segment never reaches it.
  router.add({"GET", "/web/{file}",
              [root](const HttpRequest& request, HttpResponse& response) {
                if (!root) return not_found(request, response);
                serve_under(*root, request, response);
              },
              false, false});

  // three.js: only the module builds and the examples/jsm add-ons, never its package metadata.
  std::string path = "/vendor/three";
  for (int depth = 1; depth <= kMaxVendorDepth; ++depth) {
    path += "/{p" + std::to_string(depth) + "}";
    router.add({"GET", path,
                [root](const HttpRequest& request, HttpResponse& response) {
                  const auto& p = request.path_params;
                  const bool allowed =
                      (p.size() == 2 && p[0] == "build") || (p.size() >= 3 && p[0] == "examples" && p[1] == "jsm");
                  if (!root || !allowed) return not_found(request, response);
                  serve_under(*root / "node_modules/three", request, response);
                },
                false, false});
  }
}

}  // namespace medmesh::server
