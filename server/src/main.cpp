// powdemd: the coordinator. Exit codes: 0 clean stop, 1 runtime error, 2 bad arguments or
// a refused configuration (public address without CURVE keys).
#include <csignal>
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>
#include "broker.hpp"

namespace {
std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  using namespace powdem;
  CLI::App app{"powdemd: the powdem coordinator (job queue, dispatch to workers, SQLite store)"};
  server::BrokerOptions options;
  std::string db = "powdem.db", key_file, authorized_file, log_level = "info";
  int heartbeat_ms = 1000;
  app.add_option("--bind", options.bind, "ZeroMQ endpoint for clients and workers")->capture_default_str();
  app.add_option("--db", db, "SQLite database file (created if absent)")->capture_default_str();
  app.add_option("--heartbeat-ms", heartbeat_ms, "heartbeat interval, ms")->capture_default_str()->check(CLI::Range(10, 600000));
  app.add_option("--liveness", options.liveness, "heartbeats missed before a worker is dead")
      ->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--max-attempts", options.max_attempts, "runs of a replica before it fails for good")
      ->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--curve-key", key_file, "server CURVE key pair (from `powdem keygen`): turns CURVE on")
      ->check(CLI::ExistingFile);
  app.add_option("--authorized", authorized_file, "authorised client/worker public keys (file or folder of .pub)")
      ->check(CLI::ExistingPath);
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  spdlog::set_level(spdlog::level::from_str(log_level));
  options.heartbeat_s = heartbeat_ms / 1000.0;
  const bool public_address = !proto::is_loopback_endpoint(options.bind);
  if ((public_address || !key_file.empty()) && (key_file.empty() || authorized_file.empty())) {
    spdlog::error("refusing to bind {}: {} needs CURVE keys: --curve-key SERVER.key and --authorized KEYS",
                  options.bind, public_address ? "a non-loopback address" : "CURVE");
    return 2;
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  try {
    zmq::context_t context;
    std::unique_ptr<proto::ZapHandler> zap;
    if (!key_file.empty()) {
      options.curve = proto::read_keypair(key_file);
      auto keys = proto::read_authorized_keys(authorized_file);
      spdlog::info("CURVE on: {} authorised keys", keys.size());
      zap = std::make_unique<proto::ZapHandler>(context, std::move(keys));
    }
    server::Store store(db);
    if (const int n = store.requeue_running(server::wall_clock()); n > 0)
      spdlog::warn("requeued {} replicas left running by the previous coordinator", n);
    {
      server::Broker broker(context, store, options);
      while (!g_stop) {
        try {
          broker.run(g_stop);
        } catch (const zmq::error_t& e) {
          if (e.num() != EINTR) throw;
        }
      }
    }
    spdlog::info("powdemd: stopped");
    zap.reset();
  } catch (const std::exception& e) {
    spdlog::error("powdemd: {}", e.what());
    return 1;
  }
  return 0;
}
