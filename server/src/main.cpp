// powdemd: the coordinator. Exit codes: 0 clean stop, 1 runtime error, 2 bad arguments or
// a refused configuration (public address without CURVE keys).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>
#include "broker.hpp"
#include "powdem/daemon/daemon.hpp"

int main(int argc, char** argv) {
  using namespace powdem;
  CLI::App app{"powdemd: the powdem coordinator (job queue, dispatch to workers, SQLite store)"};
  server::BrokerOptions options;
  daemon::CommonOptions common;
  std::string db = "powdem.db", key_file, authorized_file;
  app.add_option("--bind", options.bind, "ZeroMQ endpoint for clients and workers")->capture_default_str();
  app.add_option("--db", db, "SQLite database file (created if absent)")->capture_default_str();
  daemon::add_common_options(app, common, "heartbeat interval, ms");
  app.add_option("--liveness", options.liveness, "heartbeats missed before a worker is dead")
      ->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--max-attempts", options.max_attempts, "runs of a replica before it fails for good")
      ->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--curve-key", key_file, "server CURVE key pair (from `powdem keygen`): turns CURVE on")
      ->check(CLI::ExistingFile);
  app.add_option("--authorized", authorized_file, "authorised client/worker public keys (file or folder of .pub)")
      ->check(CLI::ExistingPath);
  if (const auto exit = daemon::parse(app, argc, argv, common)) return *exit;
  options.heartbeat_s = common.heartbeat_s();
  const bool public_address = !proto::is_loopback_endpoint(options.bind);
  if (const auto error = daemon::check_curve_files(key_file, "--curve-key SERVER.key", authorized_file,
                                                   "--authorized KEYS", public_address);
      !error.empty()) {
    spdlog::error("refusing to bind {}: {}{}", options.bind, public_address ? "a non-loopback address needs CURVE keys; " : "", error);
    return daemon::kExitUsage;
  }
  auto& signals = daemon::install_stop_signals();
  try {
    zmq::context_t context;
    std::unique_ptr<proto::ZapHandler> zap;
    if ((options.curve = daemon::load_keypair(key_file))) {
      auto keys = proto::read_authorized_keys(authorized_file);
      spdlog::info("CURVE on: {} authorised keys", keys.size());
      zap = std::make_unique<proto::ZapHandler>(context, std::move(keys));
    }
    server::Store store(db);
    if (const int n = store.requeue_running(server::wall_clock()); n > 0)
      spdlog::warn("requeued {} replicas left running by the previous coordinator", n);
    {
      server::Broker broker(context, store, options);
      while (!signals.stop) {
        try {
          broker.run(signals.stop);
        } catch (const zmq::error_t& e) {
          if (e.num() != EINTR) throw;
        }
      }
    }
    spdlog::info("powdemd: stopped");
    zap.reset();
  } catch (const std::exception& e) {
    spdlog::error("powdemd: {}", e.what());
    return daemon::kExitError;
  }
  return daemon::kExitOk;
}
