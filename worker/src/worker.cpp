#include "worker.hpp"
#include <cerrno>
#include <chrono>
#include <cstring>
#include <functional>
#include <malloc.h>
#include <random>
#include <spdlog/spdlog.h>
#include <stdexcept>
#include <sys/eventfd.h>
#include <unistd.h>
#include "powdem/dem/system.hpp"
#include "powdem/io/replica.hpp"
#include "powdem/io/cost_estimate.hpp"

namespace powdem::worker {

using nlohmann::json;
using proto::Command;
using Steady = std::chrono::steady_clock;

namespace {
constexpr int daemon_exit_error = 1;
double seconds_since(Steady::time_point t) { return std::chrono::duration<double>(Steady::now() - t).count(); }

std::string hostname() {
  char buffer[256] = {};
  ::gethostname(buffer, sizeof buffer - 1);
  return buffer;
}

// The checkpoint plan of one replica: the interval (the job's checkpoint_every_seconds, else
// the worker's default), where the bytes go, and the bytes a requeued replica resumes from.
struct CheckpointPlan {
  double every_s = 0.0;
  std::function<void(std::vector<std::uint8_t>, const io::CheckpointSummary&)> write;
  std::vector<std::uint8_t> resume;
};

// Runs one replica on the calling thread; never throws. The budgets (limits.hpp) are checked
// at every progress call: a breach throws io::RunError from the callback, which the runner
// passes on as the replica's failure (its message unchanged). A checkpoint to resume from
// that the runner refuses (io::CheckpointError: corrupt, another spec or format version)
// costs nothing: the replica runs from the beginning and its RESULT says why
// (`resume_refused`); one it takes is reported as `resumed_from_step`.
Finished compute(const proto::Envelope& work, int threads, const ReplicaLimits& limits, std::atomic<bool>& cancel,
                 std::atomic<double>& strain, std::atomic<double>& strain_max, std::atomic<long long>& steps,
                 CheckpointPlan plan) {
  Finished f;
  const json& b = work.body;
  f.replica = b.at("replica").get<long long>();
  f.job = work.job.empty() ? 0 : std::stoll(work.job);
  const auto index = b.at("index").get<std::uint64_t>();
  const auto seed = io::replica_seed(b.at("job_seed").get<std::uint64_t>(), index);
  json spec = b.at("spec");
  spec["seed"] = seed;
  io::ReplicaOptions options;
  options.threads = threads;
  const auto t0 = Steady::now();
  auto progress = [&](const io::ReplicaProgress& p) {
    strain = p.strain;
    strain_max = p.strain_max;
    steps = p.steps;
    if (const std::string breach = budget_breach(limits, seconds_since(t0), resident_bytes(), p.steps); !breach.empty())
      throw io::RunError(breach);
    return !cancel.load();
  };
  f.body = {{"replica", f.replica}, {"index", index}, {"seed", seed}};
  if (const std::string refused = check_sample_file(spec, limits.sample_dir); !refused.empty()) {
    f.body["kind"] = "spec";
    f.body["error"] = "bad spec: " + refused;
    return f;
  }
  if (spec.contains("checkpoint_every_seconds") && spec["checkpoint_every_seconds"].is_number())
    plan.every_s = spec["checkpoint_every_seconds"].get<double>();
  if (plan.every_s > 0.0 && plan.write) {
    options.checkpoints.every_seconds = plan.every_s;
    options.checkpoints.write = plan.write;
  }
  std::string refused;  // why the checkpoint given was not resumed from
  std::optional<long long> resumed_from;
  if (!plan.resume.empty()) {
    try {
      const io::CheckpointSummary held = io::checkpoint_summary(plan.resume);
      spdlog::info("replica {}: resuming from its checkpoint at step {} (strain {:.4g} of {:.4g}, {} bytes)", f.replica,
                   held.step, held.strain, held.strain_max, held.bytes);
      resumed_from = held.step;
      options.checkpoints.resume = std::move(plan.resume);
    } catch (const io::CheckpointError& e) {
      refused = e.what();
    }
  }
  const auto from_scratch = [&](const std::string& why) {
    refused = why;
    resumed_from.reset();
    options.checkpoints.resume.clear();
    strain = 0;
    steps = 0;
    spdlog::warn("replica {}: cannot resume from the checkpoint it was given ({}): running it from the beginning",
                 f.replica, why);
  };
  if (!refused.empty()) from_scratch(refused);
  const auto report_resume = [&] {
    if (resumed_from) f.body["resumed_from_step"] = *resumed_from;
    else if (!refused.empty()) f.body["resume_refused"] = refused;
  };
  try {
    io::ReplicaOutput out;
    try {
      out = io::run_replica(spec, options, progress);
    } catch (const io::CheckpointError& e) {
      if (!resumed_from) throw;  // not about the resume
      from_scratch(e.what());
      out = io::run_replica(spec, options, progress);
    }
    if (cancel) throw io::RunError("cancelled");
    out.result["seed"] = seed;
    out.result["index"] = index;
    f.ok = true;
    f.body["result"] = std::move(out.result);
    f.body["curve_csv"] = std::move(out.curve_csv);
  } catch (const io::SpecError& e) {
    f.body["kind"] = "spec";
    f.body["error"] = std::string("bad spec: ") + e.what();
  } catch (const std::bad_alloc&) {
    f.body["kind"] = "budget";
    f.body["error"] = "out of memory (an allocation failed at step " + std::to_string(steps.load()) + ")";
  } catch (const std::exception& e) {
    const std::string what = e.what();
    const bool breach = what.find("budget exceeded: ") != std::string::npos;
    f.body["kind"] = breach ? "budget" : cancel ? "cancelled" : "run";
    f.body["error"] = what;
  } catch (...) {
    f.body["kind"] = "run";
    f.body["error"] = "unknown exception in run_replica";
  }
  report_resume();
  return f;
}
}  // namespace

Worker::Worker(WorkerOptions options) : options_(std::move(options)), host_(hostname()) {
  {
    std::random_device rd;
    char buffer[33];
    std::snprintf(buffer, sizeof buffer, "%08x%08x%08x%08x", rd(), rd(), rd(), rd());
    session_ = buffer;
  }
  if (options_.name.empty()) {
    std::random_device rd;
    options_.name = host_ + ":" + std::to_string(::getpid()) + ":" + std::to_string(rd() % 10000);
  }
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);  // (closed across replace_process's execv)
  if (wake_fd_ < 0) throw std::runtime_error(std::string("eventfd: ") + std::strerror(errno));
}

Worker::~Worker() {
  cancel_ = true;
  if (compute_.joinable()) compute_.join();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

json Worker::hello() const {
  // (kernel: the force kernel this CPU runs, avx2 or generic: speed only, the same bits)
  return {{"name", options_.name},
          {"host", host_},
          {"threads", options_.threads},
          {"kernel", dem::kernel_isa_name(dem::kernel_isa())},
          {"session", session_}};
}

void Worker::connect() {
  checkpoint_in_flight_ = false;  // whatever was queued on the old socket is gone with it
  socket_.emplace(context_, zmq::socket_type::dealer);
  socket_->set(zmq::sockopt::linger, 0);
  socket_->set(zmq::sockopt::routing_id, options_.name);
  if (options_.key) proto::make_curve_client(*socket_, *options_.key, options_.server_key);
  proto::connect_endpoint(*socket_, options_.connect);
}

void Worker::send(Command command, const std::string& job, json body) {
  // Never blocks the loop: with no coordinator attached (a handshake refused, a socket just
  // replaced) the message is dropped; heartbeats recur, READY and an unacknowledged result
  // are sent again at the next reconnect.
  if (!proto::try_send(*socket_, {command, job, std::move(body)}))
    spdlog::debug("{} not sent: no coordinator connected", proto::command_name(command));
}

void Worker::start(const proto::Envelope& work) {
  replica_ = work.body.at("replica").get<long long>();
  job_ = work.job.empty() ? 0 : std::stoll(work.job);
  attempt_ = work.body.value("attempt", 0);
  spdlog::info("replica {} (job {} #{}, attempt {}) started{}", replica_, job_, work.body.value("index", 0), attempt_,
               work.payload.empty() ? "" : " with a checkpoint of " + std::to_string(work.payload.size()) + " bytes");
  {
    std::lock_guard lock(mutex_);
    checkpoint_.reset();
    checkpoints_replaced_ = 0;
  }
  cancel_ = false;
  strain_ = 0;
  strain_max_ = 0;
  steps_ = 0;
  breach_.clear();
  started_ = Steady::now();
  busy_ = true;
  CheckpointPlan plan;
  plan.every_s = options_.checkpoint_every_s;
  plan.resume.assign(work.payload.begin(), work.payload.end());
  // On the computing thread, between two steps: only hand the bytes over (the network thread
  // sends them); a newer checkpoint replaces one not sent yet.
  plan.write = [this, replica = replica_, job = job_, attempt = attempt_](std::vector<std::uint8_t> bytes,
                                                                           const io::CheckpointSummary& summary) {
    {
      std::lock_guard lock(mutex_);
      if (checkpoint_) ++checkpoints_replaced_;
      checkpoint_ = OutgoingCheckpoint{replica, job, attempt, std::move(bytes), summary, Steady::now()};
    }
    wake();
  };
  // The thread's copy of WORK without its bytes frame (plan.resume holds them).
  compute_ = std::thread([this, work = proto::Envelope(work.command, work.job, work.body),
                          plan = std::move(plan)]() mutable {
    Finished f;
    try {
      f = compute(work, options_.threads, options_.limits, cancel_, strain_, strain_max_, steps_, std::move(plan));
    } catch (const std::exception& e) {  // a WORK message without its fields
      f.replica = work.body.value("replica", 0LL);
      f.body = {{"replica", f.replica}, {"kind", "spec"}, {"error", std::string("bad WORK message: ") + e.what()}};
    }
    {
      std::lock_guard lock(mutex_);
      finished_ = std::move(f);
    }
    wake();
  });
}

void Worker::wake() const {
  const std::uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);  // (a full counter: already awake)
}

void Worker::collect(bool stopping) {
  std::optional<Finished> f;
  {
    std::lock_guard lock(mutex_);
    f.swap(finished_);
  }
  if (!f) return;
  compute_.join();
  {
    std::lock_guard lock(mutex_);
    checkpoint_.reset();  // of a replica that has ended: of no more use
  }
  busy_ = false;
  breach_.clear();
  ::malloc_trim(0);  // give the replica's memory back: the next one's budget counts from here
  if (f->ok) {
    // The test block's scalar strength when it has one (the worker knows no test type).
    const json& result = f->body["result"];
    const json block = result.value(result.value("test", std::string()), json::object());
    if (block.contains("strength") && block["strength"].is_number())
      spdlog::info("replica {} done: strength {:.4g} Pa", f->replica, block["strength"].get<double>());
    else
      spdlog::info("replica {} done", f->replica);
  } else {
    spdlog::warn("replica {} failed: {}", f->replica, f->body.value("error", std::string()));
  }
  ++done_count_;
  f->body["session"] = session_;
  pending_ = std::move(f);
  send(pending_->ok ? Command::Result : Command::Failed, std::to_string(pending_->job), pending_->body);
  if (!stopping) send(Command::Ready, {}, hello());
}

void Worker::send_checkpoint() {
  // The previous one unanswered: wait (its answer normally comes within milliseconds).
  if (checkpoint_in_flight_ && seconds_since(checkpoint_sent_at_) < std::max(5.0, 5 * options_.heartbeat_s)) return;
  checkpoint_in_flight_ = false;
  std::optional<OutgoingCheckpoint> c;
  long long replaced = 0;
  {
    std::lock_guard lock(mutex_);
    c.swap(checkpoint_);
    replaced = checkpoints_replaced_;
    checkpoints_replaced_ = 0;
  }
  if (!c || !busy_ || c->replica != replica_) return;
  const io::CheckpointSummary& s = c->summary;
  if (c->bytes.size() > options_.max_checkpoint_bytes) {
    spdlog::warn("replica {}: checkpoint at step {} not sent: {} bytes, above the limit of {} "
                 "(powdem-worker --max-checkpoint-bytes)", c->replica, s.step, c->bytes.size(),
                 options_.max_checkpoint_bytes);
    return;
  }
  json body = hello();
  body.update({{"replica", c->replica}, {"attempt", c->attempt}, {"test", s.test},
               {"spec_hash", std::to_string(s.spec_hash)}, {"step", s.step}, {"strain", s.strain},
               {"strain_max", s.strain_max}, {"bytes", c->bytes.size()}});
  proto::Envelope e{Command::Checkpoint, std::to_string(c->job), std::move(body)};
  e.payload.assign(c->bytes.begin(), c->bytes.end());
  const auto t0 = Steady::now();
  const bool sent = proto::try_send(*socket_, e);
  checkpoint_in_flight_ = sent;
  checkpoint_sent_at_ = Steady::now();
  spdlog::info("replica {}: checkpoint at step {} ({} bytes) {} the coordinator ({:.1f} ms after it was taken, "
               "{:.1f} ms to queue){}", c->replica, s.step, c->bytes.size(), sent ? "sent to" : "not sent: no coordinator for",
               1e3 * std::chrono::duration<double>(t0 - c->taken).count(), 1e3 * seconds_since(t0),
               replaced > 0 ? " (" + std::to_string(replaced) + " older ones replaced before sending)" : "");
}

void Worker::watch_budget() {
  if (!busy_) return;
  if (breach_.empty()) {
    // The compute thread checks the same budget at its next progress call and fails the
    // replica with this message; the watch is for stages that make no progress calls.
    breach_ = budget_breach(options_.limits, seconds_since(started_), resident_bytes(), steps_.load());
    if (!breach_.empty()) {
      breach_since_ = Steady::now();
      spdlog::warn("replica {}: {}", replica_, breach_);
    }
    return;
  }
  if (seconds_since(breach_since_) < std::max(10.0, 10 * options_.heartbeat_s)) return;
  // Still computing long after the breach: a stage without progress calls (the sample's
  // preparation), which no flag can stop. Report the breach as the replica's failure, then
  // replace this process (same arguments, name and pid; a new session), which frees it.
  const std::string error = breach_ + " (in a stage without progress checks; powdem-worker restarts to stop it)";
  spdlog::error("replica {}: {}", replica_, error);
  send(Command::Failed, std::to_string(job_),
       {{"replica", replica_}, {"kind", "budget"}, {"error", error}, {"session", session_}});
  const auto t0 = Steady::now();
  while (seconds_since(t0) < 5.0) {
    std::optional<proto::Envelope> e;
    try {
      e = proto::receive(*socket_, 100);
    } catch (const proto::ProtocolError&) {
    }
    if (e && e->command == Command::Reply && e->body.value("ack", -1LL) == replica_) break;
  }
  replace_process();
}

void Worker::replace_process() {
  std::vector<char*> args;
  for (auto& a : options_.argv) args.push_back(a.data());
  args.push_back(nullptr);
  spdlog::warn("worker {}: restarting (execv)", options_.name);
  spdlog::default_logger()->flush();
  socket_.reset();
  ::execv("/proc/self/exe", args.data());
  spdlog::critical("worker {}: execv failed: {}", options_.name, std::strerror(errno));
  std::_Exit(daemon_exit_error);
}

void Worker::on_message(const proto::Envelope& e, bool stopping) {
  switch (e.command) {
    case Command::Work:
      if (busy_) {
        // Only after a coordinator restart; it requeues that replica when we next say READY.
        spdlog::warn("WORK for replica {} ignored: busy", e.body.value("replica", 0LL));
        return;
      }
      if (stopping) {
        send(Command::Disconnect, {}, hello());  // the coordinator requeues it
        return;
      }
      start(e);
      break;
    case Command::Cancel:
      if (busy_ && e.body.value("replica", 0LL) == replica_) {
        spdlog::info("replica {} cancelled by the coordinator", replica_);
        cancel_ = true;
      }
      break;
    case Command::Reply:
      if (e.body.contains("checkpoint")) {
        checkpoint_in_flight_ = false;
        if (!e.body.value("stored", false))
          spdlog::warn("replica {}: the coordinator did not keep the checkpoint at step {} (see its log)",
                       e.body["checkpoint"].dump(), e.body.value("step", 0LL));
        break;
      }
      if (pending_ && e.body.value("ack", -1LL) == pending_->replica) {
        if (!e.body.value("stored", true))
          spdlog::warn("replica {}: the coordinator did not store it (duplicate, cancelled, or the lease was lost)",
                       pending_->replica);
        pending_.reset();
      }
      break;
    case Command::Error:
      spdlog::error("coordinator: {}", e.body.value("error", std::string()));
      break;
    default:
      break;  // HEARTBEAT: liveness already refreshed
  }
}

int Worker::run(const std::atomic<bool>& stop, const std::atomic<bool>& abort) {
  connect();
  send(Command::Ready, {}, hello());
  // "connected" only once the coordinator answers: a peer refused by the handshake (CURVE
  // key not authorised, wrong --server-key) hears nothing, and says so below.
  // (the force kernel this CPU runs: speed only, the same bits with either; docs/MODEL.md)
  spdlog::info("worker {} connecting to {} ({} threads, {} force kernel)", options_.name, options_.connect,
               options_.threads, dem::kernel_isa_name(dem::kernel_isa()));
  const auto& L = options_.limits;
  spdlog::info("budget per replica: {} s wall time, {} resident; sample files: {}", L.max_seconds,
               L.max_bytes > 0 ? io::format_bytes(L.max_bytes) : "no limit", L.sample_dir.empty() ? "refused" : "from " + L.sample_dir);
  spdlog::info("checkpoints to the coordinator: {} unless the job says (checkpoint_every_seconds), at most {}",
               options_.checkpoint_every_s > 0 ? "every " + std::to_string(options_.checkpoint_every_s) + " s" : "none",
               io::format_bytes(double(options_.max_checkpoint_bytes)));
  bool heard = false;
  auto last_heard = Steady::now(), last_sent = Steady::now(), last_progress = Steady::now();
  double backoff = options_.heartbeat_s;
  auto next_reconnect = Steady::now();
  Steady::time_point stop_since{};
  while (true) {
    const bool stopping = stop || abort;
    if (stopping && stop_since == Steady::time_point{}) {
      stop_since = Steady::now();
      spdlog::info("stopping: {}", busy_ ? (abort ? "cancelling the current replica" : "finishing the current replica")
                                         : "idle");
    }
    if (abort && busy_) cancel_ = true;
    if (stopping && !busy_ && (!pending_ || seconds_since(stop_since) > 10 * options_.heartbeat_s)) break;
    // No message stops the worker: a malformed one is logged and dropped (docs/SERVICE.md).
    std::optional<proto::Envelope> e;
    try {
      e = proto::receive(*socket_, 100, wake_fd_);
    } catch (const proto::ProtocolError& err) {
      spdlog::warn("dropped a malformed message: {}", err.what());
    }
    if (e) {
      if (!heard) spdlog::info("worker {}: connected to {}", options_.name, options_.connect);
      heard = true;
      last_heard = Steady::now();
      backoff = options_.heartbeat_s;
      try {
        on_message(*e, stopping);
      } catch (const std::exception& err) {  // a field of the wrong type
        spdlog::warn("dropped a bad {} message: {}", proto::command_name(e->command), proto::valid_utf8(err.what()));
      }
    }
    send_checkpoint();
    collect(stopping);
    if (!options_.argv.empty()) watch_budget();
    const json current = busy_ ? json(replica_) : json(nullptr);
    if (busy_ && seconds_since(last_progress) >= std::min(1.0, options_.heartbeat_s)) {
      json progress = hello();
      progress.update({{"replica", replica_}, {"strain", strain_.load()}, {"strain_max", strain_max_.load()},
                       {"steps", steps_.load()}});
      send(Command::Progress, std::to_string(job_), progress);
      last_progress = last_sent = Steady::now();
    }
    if (seconds_since(last_sent) >= options_.heartbeat_s) {
      json beat = hello();
      beat["replica"] = current;
      send(Command::Heartbeat, busy_ ? std::to_string(job_) : std::string(), beat);
      last_sent = Steady::now();
    }
    if (seconds_since(last_heard) > options_.heartbeat_s * options_.liveness && Steady::now() >= next_reconnect) {
      // Paranoid Pirate: the coordinator is silent; reconnect, then again after an
      // exponential back-off. The loop never sleeps, so heartbeats keep going out and a
      // coordinator that comes back hears from us at once.
      spdlog::warn("coordinator silent for {:.1f} s: reconnecting (next try in {:.1f} s){}", seconds_since(last_heard),
                   backoff, heard ? "" : options_.key ? "; never answered: is this worker's key authorised "
                                                        "(powdemd --workers) and --server-key the coordinator's?"
                                                      : "; never answered");
      connect();
      // The unacknowledged result first: a READY ahead of it would tell the coordinator this
      // session is idle without its replica (after a stall it then requeued the replica and
      // refused the result that followed).
      if (pending_) send(pending_->ok ? Command::Result : Command::Failed, std::to_string(pending_->job), pending_->body);
      if (busy_) {
        json beat = hello();
        beat["replica"] = replica_;
        send(Command::Heartbeat, std::to_string(job_), beat);
      } else if (!stopping) {
        send(Command::Ready, {}, hello());
      }
      next_reconnect = Steady::now() + std::chrono::duration_cast<Steady::duration>(std::chrono::duration<double>(backoff));
      backoff = std::min(2 * backoff, options_.max_backoff_s);
    }
  }
  send(Command::Disconnect, {}, hello());
  // Give the DISCONNECT a moment to leave before the socket closes (linger is 0).
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  spdlog::info("worker {} stopped after {} replicas", options_.name, done_count_);
  return 0;
}

}  // namespace powdem::worker
