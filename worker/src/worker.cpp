#include "worker.hpp"
#include <chrono>
#include <random>
#include <spdlog/spdlog.h>
#include <unistd.h>
#include "powdem/io/replica.hpp"

namespace powdem::worker {

using nlohmann::json;
using proto::Command;
using Steady = std::chrono::steady_clock;

namespace {
double seconds_since(Steady::time_point t) { return std::chrono::duration<double>(Steady::now() - t).count(); }

std::string hostname() {
  char buffer[256] = {};
  ::gethostname(buffer, sizeof buffer - 1);
  return buffer;
}

// Runs one replica on the calling thread; never throws.
Finished compute(const proto::Envelope& work, int threads, std::atomic<bool>& cancel, std::atomic<double>& strain,
                 std::atomic<double>& strain_max, std::atomic<long long>& steps) {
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
  auto progress = [&](const io::ReplicaProgress& p) {
    strain = p.strain;
    strain_max = p.strain_max;
    steps = p.steps;
    return !cancel.load();
  };
  f.body = {{"replica", f.replica}, {"index", index}, {"seed", seed}};
  try {
    io::ReplicaOutput out = io::run_replica(spec, options, progress);
    if (cancel) throw io::RunError("cancelled");
    out.result["seed"] = seed;
    out.result["index"] = index;
    f.ok = true;
    f.body["result"] = std::move(out.result);
    f.body["curve_csv"] = std::move(out.curve_csv);
  } catch (const io::SpecError& e) {
    f.body["kind"] = "spec";
    f.body["error"] = std::string("bad spec: ") + e.what();
  } catch (const std::exception& e) {
    f.body["kind"] = cancel ? "cancelled" : "run";
    f.body["error"] = e.what();
  } catch (...) {
    f.body["kind"] = "run";
    f.body["error"] = "unknown exception in run_replica";
  }
  return f;
}
}  // namespace

Worker::Worker(WorkerOptions options) : options_(std::move(options)), host_(hostname()) {
  if (options_.name.empty()) {
    std::random_device rd;
    options_.name = host_ + ":" + std::to_string(::getpid()) + ":" + std::to_string(rd() % 10000);
  }
}

Worker::~Worker() {
  cancel_ = true;
  if (compute_.joinable()) compute_.join();
}

json Worker::hello() const { return {{"name", options_.name}, {"host", host_}, {"threads", options_.threads}}; }

void Worker::connect() {
  socket_.emplace(context_, zmq::socket_type::dealer);
  socket_->set(zmq::sockopt::linger, 0);
  socket_->set(zmq::sockopt::routing_id, options_.name);
  if (options_.key) proto::make_curve_client(*socket_, *options_.key, options_.server_key);
  socket_->connect(options_.connect);
}

void Worker::send(Command command, const std::string& job, json body) {
  proto::send(*socket_, {command, job, std::move(body)});
}

void Worker::start(const proto::Envelope& work) {
  replica_ = work.body.at("replica").get<long long>();
  job_ = work.job.empty() ? 0 : std::stoll(work.job);
  spdlog::info("replica {} (job {} #{}, attempt {}) started", replica_, job_, work.body.value("index", 0),
               work.body.value("attempt", 0));
  cancel_ = false;
  strain_ = 0;
  strain_max_ = 0;
  steps_ = 0;
  busy_ = true;
  compute_ = std::thread([this, work] {
    Finished f;
    try {
      f = compute(work, options_.threads, cancel_, strain_, strain_max_, steps_);
    } catch (const std::exception& e) {  // a WORK message without its fields
      f.replica = work.body.value("replica", 0LL);
      f.body = {{"replica", f.replica}, {"kind", "spec"}, {"error", std::string("bad WORK message: ") + e.what()}};
    }
    std::lock_guard lock(mutex_);
    finished_ = std::move(f);
  });
}

void Worker::collect(bool stopping) {
  std::optional<Finished> f;
  {
    std::lock_guard lock(mutex_);
    f.swap(finished_);
  }
  if (!f) return;
  compute_.join();
  busy_ = false;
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
  pending_ = std::move(f);
  send(pending_->ok ? Command::Result : Command::Failed, std::to_string(pending_->job), pending_->body);
  if (!stopping) send(Command::Ready, {}, hello());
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
        send(Command::Disconnect);  // the coordinator requeues it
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
      if (pending_ && e.body.value("ack", -1LL) == pending_->replica) pending_.reset();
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
  spdlog::info("worker {} connected to {} ({} threads)", options_.name, options_.connect, options_.threads);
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
    if (auto e = proto::receive(*socket_, 100)) {
      last_heard = Steady::now();
      backoff = options_.heartbeat_s;
      on_message(*e, stopping);
    }
    collect(stopping);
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
      spdlog::warn("coordinator silent for {:.1f} s: reconnecting (next try in {:.1f} s)", seconds_since(last_heard),
                   backoff);
      connect();
      if (busy_) {
        json beat = hello();
        beat["replica"] = replica_;
        send(Command::Heartbeat, std::to_string(job_), beat);
      } else if (!stopping) {
        send(Command::Ready, {}, hello());
      }
      if (pending_) send(pending_->ok ? Command::Result : Command::Failed, std::to_string(pending_->job), pending_->body);
      next_reconnect = Steady::now() + std::chrono::duration_cast<Steady::duration>(std::chrono::duration<double>(backoff));
      backoff = std::min(2 * backoff, options_.max_backoff_s);
    }
  }
  send(Command::Disconnect);
  // Give the DISCONNECT a moment to leave before the socket closes (linger is 0).
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  spdlog::info("worker {} stopped after {} replicas", options_.name, done_count_);
  return 0;
}

}  // namespace powdem::worker
