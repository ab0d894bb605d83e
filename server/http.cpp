// Route matching and header helpers for the service's own request types (see http.hpp).
#include "http.hpp"

#include <algorithm>
#include <cctype>

namespace medmesh::server {

bool CaseInsensitiveLess::operator()(const std::string& a, const std::string& b) const {
  return std::lexicographical_compare(a.begin(), a.end(), b.begin(), b.end(), [](unsigned char x, unsigned char y) {
    return std::tolower(x) < std::tolower(y);
  });
}

std::optional<std::string> HttpRequest::header(const std::string& name) const {
  const auto it = headers.find(name);
  if (it == headers.end()) return std::nullopt;
  return it->second;
}

std::optional<std::string> HttpRequest::query_value(const std::string& name) const {
  const auto it = query.find(name);
  if (it == query.end()) return std::nullopt;
  return it->second;
}

void HttpResponse::set_header(const std::string& name, const std::string& value) {
  headers.erase(name);
  headers.emplace(name, value);
}

void Router::add(Route route) {
  // {name} → one path segment of safe characters; everything else matches literally.
  std::string regex;
  for (std::size_t i = 0; i < route.path.size(); ++i) {
    const char c = route.path[i];
    if (c == '{') {
      i = route.path.find('}', i);
      regex += "([A-Za-z0-9._-]+)";
    } else if (std::isalnum(static_cast<unsigned char>(c)) || c == '/' || c == '_' || c == '-') {
      regex += c;
    } else {
      regex += '\\';
      regex += c;
    }
  }
  entries_.push_back({std::move(route), std::regex(regex)});
}

Router::Match Router::match(const std::string& method, const std::string& path) const {
  Match result;
  for (const Entry& e : entries_) {
    std::smatch m;
    if (!std::regex_match(path, m, e.pattern)) continue;
    result.allowed.push_back(e.route.method);
    if (e.route.method == method && !result.route) {
      result.route = &e.route;
      for (std::size_t i = 1; i < m.size(); ++i) result.params.push_back(m[i].str());
    }
  }
  return result;
}

}  // namespace medmesh::server
