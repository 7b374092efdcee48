#pragma once
// powdem-worker: takes replicas one after another from the coordinator (Paranoid Pirate
// worker). The network thread owns the socket: heartbeats, progress, reconnection with
// exponential back-off, results kept until acknowledged. Replicas run on a second thread.
#include <atomic>
#include <chrono>
#include <vector>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <nlohmann/json.hpp>
#include <zmq.hpp>
#include "powdem/proto/envelope.hpp"
#include "powdem/proto/limits.hpp"
#include "powdem/proto/security.hpp"
#include "powdem/io/replica.hpp"
#include "limits.hpp"

namespace powdem::worker {

using Steady = std::chrono::steady_clock;

struct WorkerOptions {
  std::string connect = "tcp://127.0.0.1:5555";
  std::string name;          // routing id; default host:pid
  int threads = 1;           // OpenMP threads per replica
  double heartbeat_s = 1.0;
  int liveness = 3;
  double max_backoff_s = 32.0;
  std::optional<proto::KeyPair> key;  // own CURVE key pair
  std::string server_key;             // the coordinator's public key
  ReplicaLimits limits;               // budgets per replica, the sample folder
  // Checkpoints (docs/SERVICE.md, Checkpoints): the wall time between two, s, for a job
  // whose spec has no checkpoint_every_seconds (0: none), and the largest one sent.
  double checkpoint_every_s = 600.0;
  std::size_t max_checkpoint_bytes = proto::kMaxCheckpointBytes;
  // How to start this worker again (argv): after a budget breach in a stage the replica
  // cannot be interrupted in, the worker reports it and replaces itself (execv).
  std::vector<std::string> argv;
};

// A checkpoint the compute thread hands to the network thread, which sends it (the latest
// only: a newer one replaces one not yet sent).
struct OutgoingCheckpoint {
  long long replica = 0, job = 0;
  int attempt = 0;
  std::vector<std::uint8_t> bytes;
  io::CheckpointSummary summary;
  Steady::time_point taken{};
};

// What the compute thread hands back.
struct Finished {
  long long replica = 0, job = 0;
  bool ok = false;
  nlohmann::json body;  // RESULT or FAILED body
};

class Worker {
 public:
  explicit Worker(WorkerOptions options);
  ~Worker();
  // Runs until stop is requested and the current replica is finished and acknowledged.
  // `stop` = finish the current replica then leave; `abort` = cancel it and leave.
  int run(const std::atomic<bool>& stop, const std::atomic<bool>& abort);

 private:
  void connect();
  void send(proto::Command command, const std::string& job = {}, nlohmann::json body = nlohmann::json::object());
  void on_message(const proto::Envelope& envelope, bool stopping);
  void start(const proto::Envelope& work);
  void collect(bool stopping);  // the compute thread's outcome, if it is done
  void send_checkpoint();       // the compute thread's latest checkpoint, if there is one
  nlohmann::json hello() const;

  WorkerOptions options_;
  zmq::context_t context_;
  std::optional<zmq::socket_t> socket_;
  std::string host_;
  // Fresh per process: the coordinator takes RESULT/FAILED only from the session holding the
  // replica's lease, and tells a restart (new session) from a reconnect (docs/SERVICE.md).
  std::string session_;
  // The replica being computed.
  std::thread compute_;
  std::atomic<bool> busy_{false}, cancel_{false};
  std::atomic<double> strain_{0}, strain_max_{0};
  std::atomic<long long> steps_{0};
  long long replica_ = 0, job_ = 0;
  std::mutex mutex_;
  // An eventfd the compute thread writes to when it has finished or taken a checkpoint, so
  // that the network thread's poll returns at once (not at its next 100 ms timeout: ~5 % of
  // a 1 s replica).
  int wake_fd_ = -1;
  void wake() const;
  std::optional<Finished> finished_;  // guarded by mutex_
  std::optional<OutgoingCheckpoint> checkpoint_;  // guarded by mutex_
  long long checkpoints_replaced_ = 0;            // guarded by mutex_: newer ones came before it was sent
  // One checkpoint on the wire at a time: the next waits for the coordinator's answer (or a
  // timeout, or a new socket), so a stalled coordinator never has megabytes queued for it
  // beyond one checkpoint; meanwhile newer ones replace the one waiting.
  bool checkpoint_in_flight_ = false;
  Steady::time_point checkpoint_sent_at_{};
  int attempt_ = 0;
  std::optional<Finished> pending_;   // sent, not yet acknowledged
  int done_count_ = 0;
  // The network thread's watch over the budgets (watch_budget): the breach it saw first,
  // when, and the replica's start.
  void watch_budget();
  [[noreturn]] void replace_process();
  std::string breach_;
  Steady::time_point breach_since_{}, started_{};
};

}  // namespace powdem::worker
