#pragma once
#include <chrono>
// The coordinator: one single-threaded poll loop owning all broker state (ZeroMQ guide,
// Paranoid Pirate + Majordomo). One ROUTER socket serves workers (who ask for work) and
// clients (requests); leases and attempts live in the Store, worker liveness in memory.
#include <atomic>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <unordered_map>
#include <nlohmann/json.hpp>
#include <zmq.hpp>
#include "powdem/analysis/weibull_analysis.hpp"
#include "powdem/io/cost_estimate.hpp"
#include "powdem/proto/envelope.hpp"
#include "powdem/proto/limits.hpp"
#include "powdem/proto/security.hpp"
#include "store.hpp"

namespace powdem::server {

// Seconds since an arbitrary epoch; wall-clock in powdemd, injectable for tests.
using Clock = std::function<double()>;
double wall_clock();

struct BrokerOptions {
  std::string bind = "tcp://127.0.0.1:5555";
  double heartbeat_s = 1.0;  // interval of heartbeats both ways
  int liveness = 3;          // heartbeats missed before a worker counts as dead
  int max_attempts = 3;      // runs of one replica before it fails for good
  std::optional<proto::KeyPair> curve;  // server key pair: CURVE on
  // Per-replica budgets at submit (docs/SERVICE.md, Budgets): a spec whose estimate exceeds
  // them is refused naming the field.
  io::Budget budget{io::kDefaultMaxParticleSteps, io::kDefaultMaxMemoryBytes};
  // The largest checkpoint kept (docs/SERVICE.md, Checkpoints); a larger one is refused.
  std::size_t max_checkpoint_bytes = proto::kMaxCheckpointBytes;
};

// A request the broker refuses; code is one of bad_request, bad_spec, not_found.
struct RequestError : std::runtime_error {
  RequestError(std::string c, const std::string& what) : std::runtime_error(what), code(std::move(c)) {}
  std::string code;
};

class Broker {
 public:
  Broker(zmq::context_t& context, Store& store, BrokerOptions options, Clock clock = wall_clock);
  // Runs until `stop` becomes true.
  void run(const std::atomic<bool>& stop);
  // One turn of the loop: wait up to timeout_s for messages, then timers and dispatch.
  void turn(double timeout_s);

 private:
  // A worker is one session (a random id each worker process sends in every message;
  // "peer:ROUTING_ID" for a peer that sends none), reached at the routing id of its latest
  // message: a reconnect or a stale message under another routing id is the same worker.
  struct Worker {
    std::string session, peer;
    std::string name, host;
    std::string kernel;  // its force kernel (avx2, generic; "" from a worker that names none)
    int threads = 0;
    double expiry = 0;
    std::optional<long long> replica;
    long long job = 0;
    double strain = 0, strain_max = 0;
    long long steps = 0;       // of its replica, from its latest PROGRESS
    double lease_written = 0;  // when its replica's lease was last renewed in the store
    double dispatched_at = 0;  // when its replica was sent
    bool confirmed = false;    // it named its replica in a HEARTBEAT or PROGRESS
  };

  void on_message(const proto::Routed& routed);
  // Roles under CURVE (docs/SERVICE.md, Security): "" if the peer may send this command.
  std::string refusal(const proto::Routed& routed) const;
  void on_worker(const std::string& peer, const proto::Envelope& envelope);
  void on_client(const std::string& peer, const proto::Envelope& envelope);
  nlohmann::json handle_request(const nlohmann::json& body);  // requests.cpp
  nlohmann::json job_status(long long job);
  nlohmann::json weibull(long long job);  // requests.cpp
  // After a stored result of a job with `adaptive`: stops it once its rule holds
  // (docs/SERVICE.md, Adaptive replica count; requests.cpp).
  void check_adaptive(long long job);
  nlohmann::json worker_list();
  Worker& touch(const std::string& session, const std::string& peer, const nlohmann::json& body);
  void release(Worker& worker);
  // A CHECKPOINT: kept as the replica's latest if its sender holds the lease (docs/SERVICE.md).
  void on_checkpoint(Worker& worker, const std::string& peer, const proto::Envelope& envelope);
  void lose_worker(const std::string& session, const std::string& reason, bool graceful = false);
  void dispatch();
  void heartbeat();
  void send(const std::string& peer, proto::Command command, const std::string& job = {},
            nlohmann::json body = nlohmann::json::object());

  zmq::socket_t socket_;
  Store& store_;
  BrokerOptions options_;
  Clock clock_;
  std::unordered_map<std::string, Worker> workers_;  // by session
  std::deque<std::string> idle_;                     // sessions
  std::map<int, analysis::WeibullReference> weibull_references_;  // by sample size
  long long last_job_ = 0;  // round robin position over jobs
  double next_heartbeat_ = 0;
  // When the previous turn ended, on the real steady clock (not clock_(), which tests inject
  // and jump): the coordinator's own stalls are real time it did not run.
  std::optional<std::chrono::steady_clock::time_point> last_turn_end_;
};

}  // namespace powdem::server
