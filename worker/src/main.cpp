// powdem-worker: runs replicas for a coordinator. SIGTERM/SIGINT: stop taking work, finish
// the current replica, return it, exit 0; a second signal cancels the replica instead.
// Exit codes: 0 clean stop, 1 runtime error, 2 bad arguments.
#include <csignal>
#include <cstdlib>
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>
#include "worker.hpp"

namespace {
std::atomic<bool> g_stop{false}, g_abort{false};
void on_signal(int) {
  if (g_stop) g_abort = true;
  g_stop = true;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace powdem;
  CLI::App app{"powdem-worker: takes replicas from a powdemd coordinator and runs them"};
  worker::WorkerOptions options;
  std::string key_file, server_key_file, cache, log_level = "info";
  int heartbeat_ms = 1000;
  if (const char* env = std::getenv("POWDEM_SERVER")) options.connect = env;
  app.add_option("--connect", options.connect, "coordinator endpoint (or POWDEM_SERVER)")->capture_default_str();
  app.add_option("--threads", options.threads, "OpenMP threads per replica")->capture_default_str()->check(CLI::Range(1, 1024));
  app.add_option("--name", options.name, "worker name (default host:pid:random)");
  app.add_option("--heartbeat-ms", heartbeat_ms, "heartbeat interval, ms (as the coordinator's)")
      ->capture_default_str()->check(CLI::Range(10, 600000));
  app.add_option("--liveness", options.liveness, "heartbeats missed before reconnecting")->capture_default_str();
  app.add_option("--key", key_file, "own CURVE key pair (powdem keygen)")->check(CLI::ExistingFile);
  app.add_option("--server-key", server_key_file, "the coordinator's public key (.pub)")->check(CLI::ExistingFile);
  app.add_option("--cache", cache, "packing cache folder (sets POWDEM_CACHE)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  spdlog::set_level(spdlog::level::from_str(log_level));
  options.heartbeat_s = heartbeat_ms / 1000.0;
  if (key_file.empty() != server_key_file.empty()) {
    spdlog::error("CURVE needs both --key and --server-key");
    return 2;
  }
  if (!cache.empty()) ::setenv("POWDEM_CACHE", cache.c_str(), 1);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  try {
    if (!key_file.empty()) {
      options.key = proto::read_keypair(key_file);
      options.server_key = proto::read_public_key(server_key_file);
    }
    worker::Worker worker(options);
    return worker.run(g_stop, g_abort);
  } catch (const std::exception& e) {
    spdlog::error("powdem-worker: {}", e.what());
    return 1;
  }
}
