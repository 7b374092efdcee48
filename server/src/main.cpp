// powdemd: the coordinator. Exit codes: 0 clean stop, 1 runtime error, 2 bad arguments or
// a refused configuration (public address without CURVE keys, a database another
// coordinator holds).
#include <optional>
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>
#include "broker.hpp"
#include "coordinator_lock.hpp"
#include "powdem/daemon/daemon.hpp"

int main(int argc, char** argv) {
  using namespace powdem;
  CLI::App app{"powdemd: the powdem coordinator (job queue, dispatch to workers, SQLite store)"};
  server::BrokerOptions options;
  daemon::CommonOptions common;
  std::string db = "powdem.db", key_file, authorized_file, clients_file, workers_file;
  app.add_option("--bind", options.bind, "ZeroMQ endpoint for clients and workers")->capture_default_str();
  app.add_option("--db", db, "SQLite database file (created if absent)")->capture_default_str();
  daemon::add_common_options(app, common, "heartbeat interval, ms");
  app.add_option("--liveness", options.liveness, "heartbeats missed before a worker is dead")
      ->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--max-attempts", options.max_attempts, "runs of a replica before it fails for good")
      ->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--curve-key", key_file, "server CURVE key pair (from `powdem keygen`): turns CURVE on")
      ->check(CLI::ExistingFile);
  app.add_option("--clients", clients_file, "public keys of clients: submit, query, cancel (file or folder of .pub)")
      ->check(CLI::ExistingPath);
  app.add_option("--workers", workers_file, "public keys of workers: take and return replicas (file or folder of .pub)")
      ->check(CLI::ExistingPath);
  app.add_option("--authorized", authorized_file,
                 "public keys trusted in both roles, client and worker (e.g. one key for a private pool)")
      ->check(CLI::ExistingPath);
  std::string max_memory = "4GiB";
  app.add_option("--max-particle-steps", options.budget.max_particle_steps,
                 "refuse at submit a spec whose replica is estimated above this many particle-steps (0: no limit)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--max-memory", max_memory, "refuse at submit a spec whose replica is estimated to need more (0: no limit)")
      ->capture_default_str();
  std::string max_checkpoint = "256MiB";
  app.add_option("--max-checkpoint-bytes", max_checkpoint,
                 "largest replica checkpoint kept from a worker, e.g. 256MiB (docs/SERVICE.md, Checkpoints)")
      ->capture_default_str();
  if (const auto exit = daemon::parse(app, argc, argv, common)) return *exit;
  try {
    options.budget.max_memory_bytes = io::parse_bytes(max_memory);
  } catch (const std::invalid_argument& e) {
    spdlog::error("--max-memory: {}", e.what());
    return daemon::kExitUsage;
  }
  if (const auto limit = daemon::parse_checkpoint_limit(max_checkpoint)) options.max_checkpoint_bytes = *limit;
  else return daemon::kExitUsage;
  options.heartbeat_s = common.heartbeat_s();
  const bool public_address = !proto::is_loopback_endpoint(options.bind);
  const std::string any_keys = !clients_file.empty() ? clients_file : !workers_file.empty() ? workers_file : authorized_file;
  if (const auto error = daemon::check_curve_files(key_file, "--curve-key SERVER.key", any_keys,
                                                   "--clients KEYS, --workers KEYS or --authorized KEYS", public_address);
      !error.empty()) {
    spdlog::error("refusing to bind {}: {}{}", options.bind, public_address ? "a non-loopback address needs CURVE keys; " : "", error);
    return daemon::kExitUsage;
  }
  auto& signals = daemon::install_stop_signals();
  try {
    zmq::context_t context;
    std::unique_ptr<proto::ZapHandler> zap;
    if ((options.curve = daemon::load_keypair(key_file))) {
      proto::KeyRoles roles;
      for (const auto& [file, role] : {std::pair{clients_file, proto::kRoleClient}, std::pair{workers_file, proto::kRoleWorker},
                                       std::pair{authorized_file, proto::kRoleAny}})
        if (!file.empty()) proto::add_keys(roles, proto::read_authorized_keys(file), role);
      long n_client = 0, n_worker = 0, n_any = 0;
      for (const auto& [key, role] : roles) (role == proto::kRoleClient ? n_client : role == proto::kRoleWorker ? n_worker : n_any)++;
      spdlog::info("CURVE on: {} client keys, {} worker keys, {} keys in both roles", n_client, n_worker, n_any);
      zap = std::make_unique<proto::ZapHandler>(context, std::move(roles));
    }
    // One coordinator per database, held until exit (server/src/coordinator_lock.hpp).
    std::optional<server::CoordinatorLock> lock;
    try {
      lock.emplace(db);
    } catch (const server::LockRefused& e) {
      spdlog::error("powdemd: refusing to start: {}", e.what());
      return daemon::kExitUsage;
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
