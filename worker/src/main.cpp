// powdem-worker: runs replicas for a coordinator. SIGTERM/SIGINT: stop taking work, finish
// the current replica, return it, exit 0; a second signal cancels the replica instead.
// Exit codes: 0 clean stop, 1 runtime error, 2 bad arguments.
#include <cstdlib>
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>
#include "powdem/daemon/daemon.hpp"
#include "powdem/io/cost_estimate.hpp"
#include "worker.hpp"

int main(int argc, char** argv) {
  using namespace powdem;
  CLI::App app{"powdem-worker: takes replicas from a powdemd coordinator and runs them"};
  worker::WorkerOptions options;
  daemon::CommonOptions common;
  std::string key_file, server_key_file, cache;
  if (const char* env = std::getenv("POWDEM_SERVER")) options.connect = env;
  app.add_option("--connect", options.connect, "coordinator endpoint (or POWDEM_SERVER)")->capture_default_str();
  app.add_option("--threads", options.threads, "OpenMP threads per replica")->capture_default_str()->check(CLI::Range(1, 1024));
  app.add_option("--name", options.name, "worker name (default host:pid:random)");
  daemon::add_common_options(app, common, "heartbeat interval, ms (as the coordinator's)");
  app.add_option("--liveness", options.liveness, "heartbeats missed before reconnecting")->capture_default_str();
  app.add_option("--key", key_file, "own CURVE key pair (powdem keygen)")->check(CLI::ExistingFile);
  app.add_option("--server-key", server_key_file, "the coordinator's public key (.pub)")->check(CLI::ExistingFile);
  app.add_option("--cache", cache, "packing cache folder (sets POWDEM_CACHE)");
  std::string max_memory = "4GiB";
  app.add_option("--max-replica-seconds", options.limits.max_seconds,
                 "wall-time budget of one replica, s (0: none); a breach fails the replica")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--max-replica-memory", max_memory,
                 "resident memory budget while computing a replica, e.g. 4GiB (0: none); a breach fails the replica")
      ->capture_default_str();
  app.add_option("--sample-dir", options.limits.sample_dir,
                 "the only folder sample.sample_file may name (default: none, sample files refused)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--checkpoint-every", options.checkpoint_every_s,
                 "wall time between two checkpoints of a replica sent to the coordinator, s, for a job whose spec "
                 "has no checkpoint_every_seconds (0: none)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  std::string max_checkpoint = "256MiB";
  app.add_option("--max-checkpoint-bytes", max_checkpoint, "largest checkpoint sent to the coordinator, e.g. 256MiB")
      ->capture_default_str();
  if (const auto exit = daemon::parse(app, argc, argv, common)) return *exit;
  try {
    options.limits.max_bytes = io::parse_bytes(max_memory);
  } catch (const std::invalid_argument& e) {
    spdlog::error("--max-replica-memory: {}", e.what());
    return daemon::kExitUsage;
  }
  if (const auto limit = daemon::parse_checkpoint_limit(max_checkpoint)) options.max_checkpoint_bytes = *limit;
  else return daemon::kExitUsage;
  options.argv.assign(argv, argv + argc);
  options.heartbeat_s = common.heartbeat_s();
  if (const auto error = daemon::check_curve_files(key_file, "--key", server_key_file, "--server-key"); !error.empty()) {
    spdlog::error("{}", error);
    return daemon::kExitUsage;
  }
  // As the coordinator: a non-private endpoint only with CURVE (docs/SERVICE.md, Security),
  // so a worker never sends results in clear text over a network, nor to whoever answers.
  if (key_file.empty() && !proto::is_loopback_endpoint(options.connect)) {
    spdlog::error("refusing to connect to {}: a non-loopback address needs CURVE keys (--key and --server-key)",
                  options.connect);
    return daemon::kExitUsage;
  }
  if (!cache.empty()) ::setenv("POWDEM_CACHE", cache.c_str(), 1);
  auto& signals = daemon::install_stop_signals();
  try {
    if ((options.key = daemon::load_keypair(key_file))) options.server_key = proto::read_public_key(server_key_file);
    worker::Worker worker(options);
    return worker.run(signals.stop, signals.abort);
  } catch (const std::exception& e) {
    spdlog::error("powdem-worker: {}", e.what());
    return daemon::kExitError;
  }
}
