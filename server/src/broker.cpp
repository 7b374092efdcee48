#include "broker.hpp"
#include "powdem/io/spec.hpp"
#include <algorithm>
#include <chrono>
#include <spdlog/spdlog.h>

namespace powdem::server {

using nlohmann::json;
using proto::Command;

double wall_clock() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

Broker::Broker(zmq::context_t& context, Store& store, BrokerOptions options, Clock clock)
    : socket_(context, zmq::socket_type::router), store_(store), options_(std::move(options)), clock_(std::move(clock)) {
  socket_.set(zmq::sockopt::linger, 0);
  socket_.set(zmq::sockopt::router_handover, 1);  // a reconnecting worker keeps its routing id
  if (options_.curve) proto::make_curve_server(socket_, *options_.curve);
  proto::bind_endpoint(socket_, options_.bind);  // tcp://localhost:P and [::1] work (docs/SERVICE.md)
  next_heartbeat_ = clock_() + options_.heartbeat_s;
  spdlog::info("powdemd: listening on {}{}", options_.bind, options_.curve ? " (CURVE)" : "");
  spdlog::info("budget per replica at submit: {:.3g} particle-steps, {} (0: none)", options_.budget.max_particle_steps,
               options_.budget.max_memory_bytes > 0 ? io::format_bytes(options_.budget.max_memory_bytes) : "0");
}

void Broker::run(const std::atomic<bool>& stop) {
  while (!stop) turn(std::min(0.25, options_.heartbeat_s));
}

void Broker::turn(double timeout_s) {
  zmq::pollitem_t items[] = {{socket_.handle(), 0, ZMQ_POLLIN, 0}};
  const double wait = std::clamp(std::min(timeout_s, next_heartbeat_ - clock_()), 0.0, timeout_s);
  zmq::poll(items, 1, std::chrono::milliseconds(static_cast<long>(wait * 1000)));
  // The coordinator itself did not run (SIGSTOP, a host swapping, a debugger) for longer than
  // the poll and the last turn account for: it heard nobody in that time, so nobody's silence
  // counts against them. Every worker gets a fresh liveness period from now, before the
  // expiries below are judged; the messages queued meanwhile arrive over the next turns.
  const double expiry_period = options_.heartbeat_s * options_.liveness;
  if (last_turn_end_) {
    const double stalled =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - *last_turn_end_).count() - wait;
    if (stalled > 0.5 * expiry_period) {
      spdlog::warn("coordinator did not run for {:.1f} s: worker liveness counted again from now", stalled);
      const double now = clock_();
      for (auto& [session, w] : workers_) w.expiry = std::max(w.expiry, now + expiry_period);
    }
  }
  // Drain what is there, bounded so timers still run under load.
  for (int n = 0; n < 1000 && (items[0].revents & ZMQ_POLLIN); ++n) {
    auto routed = proto::receive_routed(socket_);
    if (routed.envelope) {
      on_message(routed);
    } else {
      spdlog::warn("protocol error from {}: {}", proto::printable(routed.peer), routed.error);
      send(routed.peer, Command::Error, {}, {{"error", "protocol error: " + routed.error}, {"code", "bad_request"}});
    }
    if (!(socket_.get(zmq::sockopt::events) & ZMQ_POLLIN)) break;
  }
  // A store that is busy (an outside writer holding the lock beyond the bounded busy
  // timeout, docs/SERVICE.md) fails this turn's timers, not the coordinator: next turn retries.
  try {
    const double now = clock_();
    if (now >= next_heartbeat_) {
      heartbeat();
      next_heartbeat_ = now + options_.heartbeat_s;
    }
    std::vector<std::string> dead;
    for (const auto& [session, w] : workers_)
      if (w.expiry < now) dead.push_back(session);
    for (const auto& session : dead) lose_worker(session, "worker went silent");
    dispatch();
  } catch (const StoreError& e) {
    spdlog::error("store: {} (retried next turn)", e.what());
  }
  last_turn_end_ = std::chrono::steady_clock::now();
}

void Broker::send(const std::string& peer, Command command, const std::string& job, json body) {
  proto::send_to(socket_, peer, {command, job, std::move(body)});
}

std::string Broker::refusal(const proto::Routed& routed) const {
  if (!options_.curve) return {};  // loopback without keys: every local peer is trusted
  const std::string& id = routed.user_id;
  const std::string role = id.substr(0, id.find(' '));
  const Command c = routed.envelope->command;
  const bool client_command = c == Command::Request;
  const bool worker_command = c == Command::Ready || c == Command::Heartbeat || c == Command::Progress ||
                              c == Command::Result || c == Command::Failed || c == Command::Disconnect ||
                              c == Command::Checkpoint;
  if (role == proto::kRoleAny) return {};
  if (client_command && role != proto::kRoleClient) return "a " + (role.empty() ? std::string("keyless") : role) + " key cannot send requests";
  if (worker_command && role != proto::kRoleWorker) return "a " + (role.empty() ? std::string("keyless") : role) + " key cannot act as a worker";
  return {};
}

void Broker::on_message(const proto::Routed& routed) {
  const std::string& peer = routed.peer;
  const proto::Envelope& e = *routed.envelope;
  if (const std::string why = refusal(routed); !why.empty()) {
    // Refused and logged; nothing changes (issue 10, "Roles and leases").
    spdlog::warn("refused {} from {} (key {}): {}", proto::command_name(e.command), proto::printable(peer),
                 proto::printable(routed.user_id.substr(routed.user_id.find(' ') + 1)), why);
    if (e.command == Command::Request) send(peer, Command::Error, e.job, {{"error", why}, {"code", "forbidden"}});
    return;
  }
  try {
    if (e.command == Command::Request) {
      on_client(peer, e);
    } else {
      on_worker(peer, e);
    }
  } catch (const std::exception& ex) {
    spdlog::error("{} from {}: {}", proto::command_name(e.command), proto::printable(peer), proto::valid_utf8(ex.what()));
    if (e.command == Command::Request)
      send(peer, Command::Error, e.job, {{"error", proto::valid_utf8(ex.what())}, {"code", "internal"}});
  }
}

namespace {
// The session a worker message comes from (docs/SERVICE.md, Protocol).
std::string session_of(const std::string& peer, const json& body) {
  if (body.contains("session") && body["session"].is_string() && !body["session"].get<std::string>().empty())
    return "s:" + body["session"].get<std::string>();
  return "peer:" + peer;
}
}  // namespace

Broker::Worker& Broker::touch(const std::string& session, const std::string& peer, const json& body) {
  auto [it, fresh] = workers_.try_emplace(session);
  Worker& w = it->second;
  w.session = session;
  w.peer = peer;  // answer where it last spoke from
  w.expiry = clock_() + options_.heartbeat_s * options_.liveness;
  if (fresh || body.contains("name")) {
    w.name = body.value("name", proto::printable(peer));
    w.host = body.value("host", std::string());
    w.threads = body.value("threads", 0);
    w.kernel = body.value("kernel", std::string());
  }
  if (fresh) spdlog::info("worker {} connected ({} threads on {})", w.name, w.threads, w.host);
  // The lease in the store follows liveness, written at most twice per expiry period.
  const double now = clock_();
  if (w.replica && now - w.lease_written > 0.5 * options_.heartbeat_s * options_.liveness) {
    store_.renew_lease(*w.replica, w.expiry);
    w.lease_written = now;
  }
  return w;
}

void Broker::release(Worker& w) {
  w.replica.reset();
  w.job = 0;
  w.strain = w.strain_max = 0;
  w.steps = 0;
  w.confirmed = false;
}

namespace {
// What a RESULT or FAILED says the worker did with the checkpoint its WORK carried.
ResumeReport resume_report(const json& b) {
  ResumeReport r;
  if (b.contains("resumed_from_step") && b["resumed_from_step"].is_number_integer())
    r.from_step = b["resumed_from_step"].get<long long>();
  if (b.contains("resume_refused") && b["resume_refused"].is_string())
    r.refused = proto::valid_utf8(b["resume_refused"].get<std::string>()).substr(0, 2000);
  return r;
}
}  // namespace

void Broker::on_checkpoint(Worker& w, const std::string& peer, const proto::Envelope& e) {
  const json& b = e.body;
  const long long r = b.at("replica").get<long long>();
  StoredCheckpoint c;
  c.test = b.at("test").get<std::string>();
  c.spec_hash = b.at("spec_hash").get<std::string>();
  c.step = b.at("step").get<long long>();
  c.strain = b.value("strain", 0.0);
  c.strain_max = b.value("strain_max", 0.0);
  const std::size_t size = e.payload.size();
  Outcome outcome = Outcome::Ignored;
  std::string why;
  double stored_ms = 0;
  if (size == 0 || size > options_.max_checkpoint_bytes) {
    why = "refused: " + std::to_string(size) + " bytes, " +
          (size == 0 ? std::string("empty") : "above the limit of " + std::to_string(options_.max_checkpoint_bytes) +
                                                  " (powdemd --max-checkpoint-bytes)");
  } else if (c.step < 0 || c.test.empty() || c.test.size() > 64 || c.spec_hash.empty() || c.spec_hash.size() > 32) {
    why = "refused: a malformed summary (test, spec_hash, step)";
  } else {
    const auto t0 = std::chrono::steady_clock::now();
    outcome = store_.store_checkpoint(r, c, e.payload, w.session, clock_());
    stored_ms = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (outcome == Outcome::Refused) why = "ignored: that session does not hold the replica's lease";
    if (outcome == Outcome::Ignored) why = "ignored: the replica is " + store_.replica_state(r) + " (not active)";
    if (outcome == Outcome::Duplicate) why = "ignored: not later than the one kept";
  }
  if (outcome == Outcome::Stored)
    spdlog::info("replica {}: checkpoint at step {} kept ({} bytes, strain {:.4g} of {:.4g}, from {}; stored in {:.1f} ms)",
                 r, c.step, size, c.strain, c.strain_max, w.name, stored_ms);
  else
    spdlog::warn("replica {}: checkpoint at step {} ({} bytes) from {} ({}) {}", r, c.step, size, w.name,
                 proto::printable(peer), why);
  send(peer, Command::Reply, e.job, {{"checkpoint", r}, {"step", c.step}, {"stored", outcome == Outcome::Stored}});
}

void Broker::on_worker(const std::string& peer, const proto::Envelope& e) {
  const json& b = e.body;
  const std::string session = session_of(peer, b);
  if (e.command == Command::Disconnect) {
    lose_worker(session, "worker disconnected", /*graceful=*/true);
    return;
  }
  const bool fresh = !workers_.count(session);
  Worker& w = touch(session, peer, b);
  const double now = clock_();
  const double expiry_period = options_.heartbeat_s * options_.liveness;
  switch (e.command) {
    case Command::Ready:
      if (fresh && b.contains("session")) {
        // A new session under a known name: that process restarted and its old session is
        // gone (its replica goes back by Store::lose's rule), without waiting for silence.
        std::vector<std::string> old;
        for (const auto& [s, other] : workers_)
          if (s != session && other.name == w.name) old.push_back(s);
        for (const auto& s : old) lose_worker(s, "worker " + w.name + " restarted");
      }
      if (w.replica) {
        // The same session cannot have restarted: a READY sent before its WORK arrived is
        // stale; one long after means the WORK never reached it. Either way no attempt is
        // burnt (the lease was never confirmed, or it is counted by Store::lose's rule).
        if (now - w.dispatched_at < expiry_period && !w.confirmed) break;
        // The same live session says it is idle: it did not die of the replica, so the
        // requeue costs no attempt (a result of it still in flight is then refused).
        const auto state = store_.lose(*w.replica, "worker " + w.name + " idle without its replica (same session: not counted)",
                                       options_.max_attempts, now, /*graceful=*/true);
        spdlog::warn("worker {} is idle but held replica {}: {}", w.name, *w.replica, state);
        release(w);
      }
      if (std::find(idle_.begin(), idle_.end(), session) == idle_.end()) idle_.push_back(session);
      store_.worker_seen(w.name, w.host, w.threads, "idle", now);
      break;
    case Command::Heartbeat:
    case Command::Progress: {
      const bool names_none = !b.contains("replica") || b["replica"].is_null();
      if (fresh && names_none) {
        idle_.push_back(session);  // an idle worker that knew the previous coordinator
        store_.worker_seen(w.name, w.host, w.threads, "idle", now);
      }
      if (names_none && w.replica && b.contains("session") && now - w.dispatched_at > 2 * options_.heartbeat_s) {
        // A real worker (it sends its session) says it computes nothing: its WORK was lost.
        const auto state = store_.lose(*w.replica, "WORK never reached " + w.name, options_.max_attempts, now);
        spdlog::warn("replica {}: WORK never reached {}: {}", *w.replica, w.name, state);
        release(w);
        if (std::find(idle_.begin(), idle_.end(), session) == idle_.end()) idle_.push_back(session);
      }
      if (b.contains("replica") && b["replica"].is_number_integer()) {
        const long long r = b["replica"].get<long long>();
        if (!w.replica && store_.adopt(r, w.name, session, now)) {
          spdlog::info("worker {} still computes replica {}: adopted", w.name, r);
          idle_.erase(std::remove(idle_.begin(), idle_.end(), session), idle_.end());
        }
        if (!w.replica && store_.replica_state(r) == "running" && store_.lease_session(r) == session) {
          w.replica = r;
          w.job = e.job.empty() ? 0 : std::stoll(e.job);
          w.dispatched_at = now;
        }
        if (w.replica == r && !w.confirmed) {
          store_.confirm(r, session);
          w.confirmed = true;
        }
        if (e.command == Command::Progress && w.replica == r) {
          w.strain = b.value("strain", 0.0);
          w.strain_max = b.value("strain_max", 0.0);
          w.steps = b.value("steps", 0LL);
        }
      }
      break;
    }
    case Command::Result:
    case Command::Failed: {
      const long long r = b.at("replica").get<long long>();
      Outcome outcome = Outcome::Stored;
      if (e.command == Command::Result) {
        const json& result = b.at("result");
        if (const auto invalid = io::check_result(result); !invalid.empty())
          outcome = store_.store_failure(r, std::nullopt, "invalid result from worker " + w.name + ": " + invalid, session, now);
        else
          outcome = store_.store_result(r, result, b.value("curve_csv", std::string()), w.name, session, now,
                                        resume_report(b));
      } else if (b.value("kind", std::string()) != "cancelled") {
        const std::optional<long long> seed =
            b.contains("seed") && b["seed"].is_number_integer() ? std::optional<long long>(b["seed"].get<long long>()) : std::nullopt;
        outcome = store_.store_failure(r, seed, b.value("error", std::string("unknown error")), session, now,
                                       resume_report(b));
        if (outcome == Outcome::Stored) spdlog::warn("replica {} failed on {}: {}", r, w.name, b.value("error", std::string()));
      }
      const char* what = e.command == Command::Result ? "result" : "failure";
      if (outcome == Outcome::Duplicate) spdlog::info("replica {}: duplicate {} from {} ignored", r, what, w.name);
      if (outcome == Outcome::Ignored) spdlog::info("replica {}: {} from {} ignored (not active)", r, what, w.name);
      if (outcome == Outcome::Refused)
        spdlog::warn("replica {}: {} from {} ({}) refused: that session does not hold the replica's lease", r, what,
                     w.name, proto::printable(peer));
      // Acknowledged either way, so that a worker that lost its lease drops it.
      send(peer, Command::Reply, e.job, {{"ack", r}, {"stored", outcome == Outcome::Stored}});
      if (w.replica == r) release(w);
      if (outcome == Outcome::Stored && e.command == Command::Result) check_adaptive(store_.job_of(r));
      if (outcome == Outcome::Stored && (b.contains("resumed_from_step") || b.contains("resume_refused")))
        spdlog::info("replica {}: {}", r, b.contains("resumed_from_step")
                                              ? "resumed from step " + b["resumed_from_step"].dump()
                                              : "checkpoint refused by the worker, ran from the beginning: " +
                                                    b.value("resume_refused", std::string()));
      break;
    }
    case Command::Checkpoint:
      on_checkpoint(w, peer, e);
      break;
    default:
      spdlog::warn("unexpected {} from worker {}", proto::command_name(e.command), w.name);
  }
}

void Broker::lose_worker(const std::string& session, const std::string& reason, bool graceful) {
  auto it = workers_.find(session);
  if (it == workers_.end()) return;
  Worker& w = it->second;
  const double now = clock_();
  if (w.replica) {
    const auto state = store_.lose(*w.replica, reason + " (" + w.name + ")", options_.max_attempts, now, graceful);
    spdlog::warn("{}: {} lost replica {} -> {}", reason, w.name, *w.replica, state);
  } else {
    spdlog::info("{}: {}", reason, w.name);
  }
  store_.worker_seen(w.name, w.host, w.threads, reason == "worker disconnected" ? "gone" : "lost", now);
  idle_.erase(std::remove(idle_.begin(), idle_.end(), session), idle_.end());
  workers_.erase(it);
}

void Broker::heartbeat() {
  for (const auto& [session, w] : workers_) send(w.peer, Command::Heartbeat);
}

void Broker::dispatch() {
  while (!idle_.empty()) {
    auto next = store_.next_queued(last_job_);
    if (!next) return;
    const std::string session = idle_.front();
    idle_.pop_front();
    auto it = workers_.find(session);
    if (it == workers_.end()) continue;
    Worker& w = it->second;
    const double now = clock_();
    store_.mark_running(next->replica, w.name, session, now, now + options_.heartbeat_s * options_.liveness);
    w.replica = next->replica;
    w.job = next->job;
    w.lease_written = now;
    w.dispatched_at = now;
    w.confirmed = false;
    last_job_ = next->job;
    json body = {{"replica", next->replica}, {"index", next->index}, {"job_seed", next->spec.at("seed")},
                 {"attempt", next->attempt}, {"spec", next->spec}};
    proto::Envelope work{Command::Work, std::to_string(next->job), {}};
    if (auto& c = next->checkpoint) {
      // The replica's latest checkpoint goes with it (bytes frame); the worker resumes from it.
      body["checkpoint"] = {{"test", c->test}, {"spec_hash", c->spec_hash}, {"step", c->step}, {"strain", c->strain},
                            {"strain_max", c->strain_max}, {"bytes", c->bytes.size()}, {"attempt", c->attempt}};
      spdlog::info("replica {} (job {} #{}) -> {} with its checkpoint at step {} ({} bytes, attempt {})",
                   next->replica, next->job, next->index, w.name, c->step, c->bytes.size(), c->attempt);
      work.payload = std::move(c->bytes);
    } else {
      spdlog::debug("replica {} (job {} #{}) -> {}", next->replica, next->job, next->index, w.name);
    }
    work.body = std::move(body);
    proto::send_to(socket_, w.peer, work);
  }
}

}  // namespace powdem::server
