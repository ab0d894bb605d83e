// Prometheus text format 0.0.4: "# HELP", "# TYPE", one line per series, histograms as cumulative
// _bucket{le=…} lines ending at +Inf, then _sum and _count; label values escaped (\\ \" \n).
#include "metrics.hpp"

#include <cmath>
#include <sstream>

namespace medmesh::server {
namespace {

std::string escape(const std::string& v) {
  std::string out;
  for (char c : v) {
    if (c == '\\')
      out += "\\\\";
    else if (c == '"')
      out += "\\\"";
    else if (c == '\n')
      out += "\\n";
    else
      out += c;
  }
  return out;
}

std::string label_text(const Labels& labels, const std::string& extra = {}) {
  if (labels.empty() && extra.empty()) return {};
  std::string s = "{";
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (i) s += ',';
    s += labels[i].first + "=\"" + escape(labels[i].second) + '"';
  }
  if (!extra.empty()) s += (labels.empty() ? "" : ",") + extra;
  return s + '}';
}

std::string number(double v) {
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  std::ostringstream o;
  o.precision(12);
  o << v;
  return o.str();
}

}  // namespace

void Metrics::declare(const std::string& name, std::string type, std::string help, std::vector<double> buckets) {
  families_[name] = Family{std::move(type), std::move(help), std::move(buckets)};
}

Metrics::Metrics() {
  const std::vector<double> latency{0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120};
  declare("medmesh_requests_total", "counter", "HTTP requests answered, by route, method and status code");
  declare("medmesh_request_duration_seconds", "histogram", "HTTP request latency by route", latency);
  declare("medmesh_request_bytes_total", "counter", "Request body bytes received");
  declare("medmesh_response_bytes_total", "counter", "Response body bytes sent");
  declare("medmesh_stage_duration_seconds", "histogram", "Time per pipeline stage of a job", latency);
  declare("medmesh_jobs_total", "counter", "Jobs finished, by outcome");
  declare("medmesh_job_duration_seconds", "histogram", "Time from a job's arrival to its end, by outcome", latency);
  declare("medmesh_rejected_total", "counter", "Work refused before it was queued, by reason");
  declare("medmesh_queue_depth", "gauge", "Jobs waiting for a worker");
  declare("medmesh_queue_capacity", "gauge", "Jobs that may wait before 503");
  declare("medmesh_workers_busy", "gauge", "Workers running a job");
  declare("medmesh_workers", "gauge", "Workers in the pool");
  declare("medmesh_threads_per_job", "gauge", "TBB threads each job may use");
  declare("medmesh_jobs_stored", "gauge", "Jobs held in memory (queued, running or finished within the TTL)");
  declare("medmesh_shared_queue_depth", "gauge",
          "Jobs queued or running across all replicas (--redis); scale replicas on this");
  declare("medmesh_job_store_up", "gauge", "1 while the shared job store (--redis) answers");
  declare("medmesh_jobs_held", "gauge", "Shared jobs this replica has claimed and not yet finished (--redis)");
  declare("medmesh_models_loaded", "gauge", "Models loaded at start");
  declare("medmesh_draining", "gauge", "1 while shutting down");
  declare("medmesh_heap_in_use_bytes", "gauge",
          "Bytes malloc has handed out and not had back (glibc mallinfo2: arenas and mapped blocks); "
          "beside the resident size it tells a leak from a heap that is only fragmented (0 where another "
          "allocator replaces glibc's, e.g. under a sanitizer)");
  declare("process_resident_memory_bytes", "gauge", "Resident memory of this process");
}

void Metrics::add_counter(const std::string& name, const Labels& labels, double value) {
  std::lock_guard lock(mutex_);
  series_[name][labels].value += value;
}

void Metrics::set_gauge(const std::string& name, const Labels& labels, double value) {
  std::lock_guard lock(mutex_);
  series_[name][labels].value = value;
}

void Metrics::observe(const std::string& name, const Labels& labels, double value) {
  std::lock_guard lock(mutex_);
  const auto fam = families_.find(name);
  if (fam == families_.end()) return;
  Series& s = series_[name][labels];
  const auto& b = fam->second.buckets;
  if (s.counts.empty()) s.counts.assign(b.size() + 1, 0);
  std::size_t i = 0;
  while (i < b.size() && value > b[i]) ++i;
  ++s.counts[i];
  ++s.count;
  s.value += value;
}

void Metrics::record_request(const std::string& route, const std::string& method, int status, double seconds,
                             std::size_t bytes_in, std::size_t bytes_out) {
  add_counter("medmesh_requests_total", {{"route", route}, {"method", method}, {"code", std::to_string(status)}});
  observe("medmesh_request_duration_seconds", {{"route", route}}, seconds);
  if (bytes_in) add_counter("medmesh_request_bytes_total", {{"route", route}}, static_cast<double>(bytes_in));
  if (bytes_out) add_counter("medmesh_response_bytes_total", {{"route", route}}, static_cast<double>(bytes_out));
}

std::string Metrics::render() const {
  std::lock_guard lock(mutex_);
  std::ostringstream out;
  for (const auto& [name, fam] : families_) {
    out << "# HELP " << name << ' ' << fam.help << '\n' << "# TYPE " << name << ' ' << fam.type << '\n';
    const auto it = series_.find(name);
    if (it == series_.end()) {
      if (fam.type == "gauge") out << name << " 0\n";
      continue;
    }
    for (const auto& [labels, s] : it->second) {
      if (fam.type != "histogram") {
        out << name << label_text(labels) << ' ' << number(s.value) << '\n';
        continue;
      }
      std::uint64_t cumulative = 0;
      for (std::size_t i = 0; i <= fam.buckets.size(); ++i) {
        cumulative += i < s.counts.size() ? s.counts[i] : 0;
        const double le = i < fam.buckets.size() ? fam.buckets[i] : INFINITY;
        out << name << "_bucket" << label_text(labels, "le=\"" + number(le) + '"') << ' ' << cumulative << '\n';
      }
      out << name << "_sum" << label_text(labels) << ' ' << number(s.value) << '\n';
      out << name << "_count" << label_text(labels) << ' ' << s.count << '\n';
    }
  }
  return out.str();
}

}  // namespace medmesh::server
