#pragma once
// Prometheus text exposition 0.0.4, hand-written (no Prometheus client in Debian 12;
// docs/architecture.md, "Third-party libraries"): labelled counters, gauges and fixed-bucket histograms.
#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace medmesh::server {

using Labels = std::vector<std::pair<std::string, std::string>>;

class Metrics {
 public:
  Metrics();

  void add_counter(const std::string& name, const Labels& labels, double value = 1.0);
  void set_gauge(const std::string& name, const Labels& labels, double value);
  void observe(const std::string& name, const Labels& labels, double value);

  // Request accounting in one call: count, latency histogram, bytes in and out.
  void record_request(const std::string& route, const std::string& method, int status, double seconds,
                      std::size_t bytes_in, std::size_t bytes_out);

  // The exposition text (live gauges are set by the caller just before).
  std::string render() const;

 private:
  struct Family {
    std::string type;  // counter | gauge | histogram
    std::string help;
    std::vector<double> buckets;  // histograms
  };
  struct Series {
    double value = 0;                   // counter/gauge; histogram sum
    std::vector<std::uint64_t> counts;  // histogram bucket counts (not cumulative) + overflow
    std::uint64_t count = 0;
  };
  void declare(const std::string& name, std::string type, std::string help, std::vector<double> buckets = {});

  mutable std::mutex mutex_;
  std::map<std::string, Family> families_;
  std::map<std::string, std::map<Labels, Series>> series_;
};

}  // namespace medmesh::server
