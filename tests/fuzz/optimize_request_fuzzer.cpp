// libFuzzer target for the service's request layer without HTTP (server/request_parsing.cpp): the
// query grammar, media types, magic-number sniffing and the declared/sniffed type check. Input
// layout: the Content-Type line, a query line ("k=v&k=v"), a multipart file name line, then the
// body. Anything but a medmesh::Error (the 4xx the handler turns it into) is a finding. Run e.g.
//   ./optimize_request_fuzzer -max_len=4096 -dict=tests/fuzz/request.dict corpus/
// (the default model is found as medmesh finds it: $MEDMESH_MODEL or the source tree's models/).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "medmesh/error.hpp"
#include "model_registry.hpp"
#include "request_parsing.hpp"

namespace {

std::string_view take_line(std::string_view& rest) {
  const std::size_t end = rest.find('\n');
  const std::string_view line = rest.substr(0, end);
  rest = end == std::string_view::npos ? std::string_view{} : rest.substr(end + 1);
  return line;
}

const medmesh::server::ModelRegistry& models() {
  static const medmesh::server::ModelRegistry registry = [] {
    std::vector<std::string> problems;
    return medmesh::server::ModelRegistry::load(std::nullopt, problems);
  }();
  return registry;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view rest(reinterpret_cast<const char*>(data), size);
  const std::string_view content_type = take_line(rest);
  std::string_view query = take_line(rest);
  const std::string_view filename = take_line(rest);
  medmesh::server::HttpRequest request;
  request.method = "POST";
  request.path = "/v1/optimize";
  while (!query.empty()) {
    const std::size_t amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    const std::size_t eq = pair.find('=');
    request.query.emplace(std::string(pair.substr(0, eq)),
                          eq == std::string_view::npos ? std::string() : std::string(pair.substr(eq + 1)));
  }
  request.upload = medmesh::server::Upload{std::make_shared<const std::string>(rest), std::string(content_type),
                                           std::string(filename), !filename.empty()};
  try {
    (void)medmesh::server::parse_optimize_request(request, models());
  } catch (const medmesh::Error&) {}
  return 0;
}
