#pragma once
// JSON-lines logs on stderr through an asynchronous spdlog logger (pattern %v: spdlog's patterns do
// not JSON-escape, so we build and escape the record ourselves; docs/architecture.md, "Third-party
// libraries"). Records carry ids and timings, never mesh or volume contents, file names or DICOM
// identifiers.
#include <string>

#include <nlohmann/json.hpp>

namespace medmesh::server {

void init_logging(const std::string& level);
// Adds "ts" and "level" and writes one line.
void log_event(const std::string& level, nlohmann::json record);
// A crash (SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT) leaves one JSON record on stderr before the
// process dies of it; records still queued in the logger are lost.
void install_fatal_signal_record();
// Writes what is queued and stops logging; call once, at exit.
void flush_logs();

}  // namespace medmesh::server
