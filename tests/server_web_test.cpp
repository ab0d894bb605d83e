// medmeshd's viewer routes over loopback: the page carries the CSP of docs/architecture.md ("Third-party libraries")
// with the hash of its import map, files come with their allow-listed types and ETags, nothing outside the web root is
// reachable (dot segments, encoded slashes, symbolic links, other extensions), a missing install says how to fix it,
// and the CORS and cache headers of the API are right.
#include <openssl/evp.h>

#include "server_support.hpp"

namespace medmesh::test {
namespace {

namespace fs = std::filesystem;

constexpr const char* kImportMap = R"({"imports": {"three": "/vendor/three/build/three.module.js"}})";

void write_file(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

std::string sha256_base64(const std::string& text) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(text.data(), text.size(), digest, &n, EVP_sha256(), nullptr);
  unsigned char out[64] = {};
  EVP_EncodeBlock(out, digest, static_cast<int>(n));
  return reinterpret_cast<const char*>(out);
}

// A web root like web/ after `npm ci`, plus files that must never be served.
fs::path make_web_root(const fs::path& dir, bool with_three) {
  fs::remove_all(dir);
  write_file(dir / "root/index.html",
             std::string("<!doctype html><html><head><script type=\"importmap\">") + kImportMap +
                 "</script><script type=\"module\" src=\"/web/app.js\"></script></head></html>");
  write_file(dir / "root/app.js", "console.log('app');\n");
  write_file(dir / "root/style.css", "body{}\n");
  write_file(dir / "root/notes.txt", "not an allowed extension\n");
  write_file(dir / "root/.hidden.js", "dotfile\n");
  write_file(dir / "outside.js", "SECRET outside the web root\n");
  fs::create_symlink(dir / "outside.js", dir / "root/link.js");
  if (with_three) {
    write_file(dir / "root/node_modules/three/build/three.module.js", "export const REVISION = '187';\n");
    write_file(dir / "root/node_modules/three/package.json", "{\"name\": \"three\"}\n");
    write_file(dir / "root/node_modules/three/src/secret.js", "SECRET not under build/ or examples/jsm/\n");
    write_file(dir / "root/node_modules/three/examples/jsm/libs/draco/draco_decoder.wasm",
               std::string("\0asm\1\0\0\0", 8));
  }
  return dir / "root";
}

class ServerWeb : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const fs::path base = temp_dir() / "web-test";
    models_ = new fs::path(base / "models");
    write_tiny_model(*models_);
    const fs::path root = make_web_root(base / "full", true);
    server_ = new Medmeshd({"--models", models_->string(), "--web-root", root.string(), "--cors-origin",
                            "http://viewer.example", "--web-api-origin", "http://127.0.0.1:9999", "--token", kToken});
    contract_ = new Contract();
  }
  static void TearDownTestSuite() {
    delete server_;
    delete contract_;
    delete models_;
  }

  static httplib::Result get(const std::string& target, const httplib::Headers& headers = {}) {
    auto c = server_->client();
    return c.Get(target.c_str(), headers);
  }

  static constexpr const char* kToken = "web-test-token";
  static inline fs::path* models_ = nullptr;
  static inline Medmeshd* server_ = nullptr;
  static inline Contract* contract_ = nullptr;
};

TEST_F(ServerWeb, PageCarriesThePolicyWithTheImportMapHash) {
  const auto res = get("/");  // no token: the page must load before the user can type one
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  contract_->check("GET", "/", res);
  EXPECT_EQ(res->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(res->body.find("importmap"), std::string::npos);
  const std::string csp = res->get_header_value("Content-Security-Policy");
  const std::vector<std::string> parts{
      "default-src 'self'",         "script-src 'self' 'wasm-unsafe-eval' 'sha256-" + sha256_base64(kImportMap) + "'",
      "worker-src blob:",           "connect-src 'self' http://127.0.0.1:9999",
      "img-src 'self' blob: data:", "object-src 'none'",
      "frame-ancestors 'none'"};
  for (const std::string& part : parts)
    EXPECT_NE(csp.find(part), std::string::npos) << "missing \"" << part << "\" in " << csp;
  EXPECT_EQ(csp.find("unsafe-inline"), std::string::npos) << csp;
  EXPECT_EQ(res->get_header_value("X-Content-Type-Options"), "nosniff");
  EXPECT_EQ(res->get_header_value("Cache-Control"), "no-cache");

  // Revalidation: the same bytes give the same ETag and a 304 without a body.
  const std::string tag = res->get_header_value("ETag");
  ASSERT_FALSE(tag.empty());
  const auto again = get("/", {{"If-None-Match", "\"other\", " + tag}});
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 304);
  EXPECT_TRUE(again->body.empty());
}

TEST_F(ServerWeb, FilesComeWithAllowListedTypes) {
  const std::pair<const char*, const char*> files[] = {
      {"/web/app.js", "text/javascript; charset=utf-8"},
      {"/web/style.css", "text/css; charset=utf-8"},
      {"/vendor/three/build/three.module.js", "text/javascript; charset=utf-8"},
      {"/vendor/three/examples/jsm/libs/draco/draco_decoder.wasm", "application/wasm"},
  };
  for (const auto& [path, type] : files) {
    SCOPED_TRACE(path);
    const auto res = get(path);
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 200) << res->body;
    EXPECT_EQ(res->get_header_value("Content-Type"), type);
    EXPECT_FALSE(res->get_header_value("ETag").empty());
    EXPECT_EQ(res->get_header_value("X-Content-Type-Options"), "nosniff");
  }
  contract_->check("GET", "/web/{file}", get("/web/app.js"));
  contract_->check("GET", "/vendor/three/{path}", get("/vendor/three/examples/jsm/libs/draco/draco_decoder.wasm"));
  EXPECT_EQ(get("/vendor/three/examples/jsm/libs/draco/draco_decoder.wasm")->body.size(), 8u);
}

// Requests written by hand: a client library would normalise the dot segments away.
TEST_F(ServerWeb, NothingOutsideTheWebRootIsServed) {
  const char* targets[] = {
      "/web/../../etc/passwd",
      "/web/..%2F..%2F..%2F..%2Fetc%2Fpasswd",
      "/web/%2e%2e/%2e%2e/outside.js",
      "/web/..",
      "/vendor/three/build/../../../../../../etc/passwd",
      "/vendor/three/examples/jsm/%2e%2e/%2e%2e/%2e%2e/%2e%2e/outside.js",
      "/vendor/three/build/..%2F..%2F..%2F..%2Foutside.js",
      "/web/link.js",       // a symbolic link out of the root
      "/web/notes.txt",     // extension not on the allow-list
      "/web/.hidden.js",    // dotfile
      "/web/node_modules",  // a folder
      "/vendor/three/package.json",
      "/vendor/three/src/secret.js",
      "/vendor/three/build/missing.js",
      "/etc/passwd",
  };
  for (const char* target : targets) {
    SCOPED_TRACE(target);
    const RawResponse r = raw_exchange(
        server_->port(), std::string("GET ") + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(r.status, 404) << r.head;
    EXPECT_EQ(r.body.find("SECRET"), std::string::npos);
    EXPECT_EQ(r.body.find("root:"), std::string::npos);
  }
  const RawResponse control =
      raw_exchange(server_->port(), "GET /web/app.js HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(control.status, 200) << "the same hand-written request reaches a file that exists";
  EXPECT_TRUE(get("/healthz")) << "the service survived";
}

TEST_F(ServerWeb, MissingInstallSaysHowToFixIt) {
  const fs::path base = temp_dir() / "web-test";
  Medmeshd no_three({"--models", models_->string(), "--web-root", make_web_root(base / "bare", false).string()});
  Medmeshd no_root({"--models", models_->string(), "--web-root", (base / "does-not-exist").string()});
  for (Medmeshd* server : {&no_three, &no_root}) {
    auto c = server->client();
    const auto res = c.Get("/");
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 503);
    EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json");
    const json body = json::parse(res->body, nullptr, false);
    EXPECT_EQ(body.value("title", ""), "Web viewer not installed");
    EXPECT_NE(body.value("detail", "").find("npm ci --prefix web"), std::string::npos) << res->body;
    contract_->check("GET", "/", res);
  }
  auto c = no_three.client();
  EXPECT_EQ(c.Get("/web/app.js")->status, 200) << "the page's own files do not need three";
}

// --web-api-origin is written into the page's CSP: anything but a bare origin is refused at start.
TEST_F(ServerWeb, ApiOriginsMustBeBareOrigins) {
  Medmeshd bad({"--models", models_->string(), "--web-api-origin", "http://a.example; script-src *"}, false);
  EXPECT_EQ(bad.wait_exit(30), 2);
  EXPECT_NE(bad.log().find("is not an origin"), std::string::npos) << bad.log();
}

TEST_F(ServerWeb, CorsFromTheAllowListOnly) {
  const httplib::Headers auth{{"Authorization", std::string("Bearer ") + kToken}};
  httplib::Headers listed = auth, foreign = auth;
  listed.emplace("Origin", "http://viewer.example");
  foreign.emplace("Origin", "http://evil.example");
  const auto ok = get("/v1/models", listed);
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
  EXPECT_EQ(ok->get_header_value("Access-Control-Allow-Origin"), "http://viewer.example");
  EXPECT_EQ(ok->get_header_value("Vary"), "Origin");
  EXPECT_FALSE(ok->has_header("Access-Control-Allow-Credentials")) << "bearer tokens, not cookies";
  const std::string expose = ok->get_header_value("Access-Control-Expose-Headers");
  for (const char* h : {"X-Request-Id", "Content-Length", "ETag", "Content-Disposition", "X-Medmesh-Faces",
                        "X-Medmesh-Pipeline", "X-Medmesh-Slice-Prior", "X-Medmesh-Mesh-Grid", "Idempotent-Replayed"})
    EXPECT_NE(expose.find(h), std::string::npos) << h << " not exposed: " << expose;

  const auto refused = get("/v1/models", foreign);
  ASSERT_TRUE(refused);
  EXPECT_FALSE(refused->has_header("Access-Control-Allow-Origin"));
  EXPECT_EQ(refused->get_header_value("Vary"), "Origin") << "caches must key on Origin";

  // Preflight of an upload with a token: no token needed on OPTIONS itself.
  auto c = server_->client();
  const auto preflight = c.Options("/v1/jobs", {{"Origin", "http://viewer.example"},
                                                {"Access-Control-Request-Method", "POST"},
                                                {"Access-Control-Request-Headers", "authorization, content-type"}});
  ASSERT_TRUE(preflight);
  EXPECT_EQ(preflight->status, 204);
  EXPECT_EQ(preflight->get_header_value("Access-Control-Allow-Origin"), "http://viewer.example");
  EXPECT_NE(preflight->get_header_value("Access-Control-Allow-Methods").find("POST"), std::string::npos);
  const std::string allowed = preflight->get_header_value("Access-Control-Allow-Headers");
  EXPECT_NE(allowed.find("Authorization"), std::string::npos);
  EXPECT_NE(allowed.find("Content-Type"), std::string::npos);
  EXPECT_NE(allowed.find("Idempotency-Key"), std::string::npos);
  EXPECT_FALSE(preflight->get_header_value("Access-Control-Max-Age").empty());
}

TEST_F(ServerWeb, ResultsAreAttachmentsNoCacheKeeps) {
  const httplib::Headers auth{{"Authorization", std::string("Bearer ") + kToken}};
  EXPECT_EQ(get("/v1/models")->status, 401) << "the API stays protected";
  const std::string body = as_string(io::write_mesh(staircase_sphere(6.0), io::MeshFormat::Ply));
  auto c = server_->client();
  const auto job = c.Post("/v1/jobs", auth, body, "application/x-ply");
  ASSERT_TRUE(job);
  ASSERT_EQ(job->status, 202) << job->body;
  EXPECT_EQ(job->get_header_value("Cache-Control"), "private, no-store");
  const std::string self = json::parse(job->body)["links"]["self"];
  for (int i = 0; i < 600 && json::parse(get(self, auth)->body)["state"] != "succeeded"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const auto result = get(self + "/result", auth);
  ASSERT_TRUE(result);
  ASSERT_EQ(result->status, 200) << result->body;
  EXPECT_EQ(result->get_header_value("Content-Disposition"), "attachment; filename=\"result.drc\"");
  EXPECT_EQ(result->get_header_value("Cache-Control"), "private, no-store");
  EXPECT_EQ(result->get_header_value("ETag").size(), 34u);
  EXPECT_EQ(result->get_header_value("X-Content-Type-Options"), "nosniff");
  contract_->check("GET", "/v1/jobs/{id}/result", result);
}

}  // namespace
}  // namespace medmesh::test
