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
}

void Broker::run(const std::atomic<bool>& stop) {
  while (!stop) turn(std::min(0.25, options_.heartbeat_s));
}

void Broker::turn(double timeout_s) {
  zmq::pollitem_t items[] = {{socket_.handle(), 0, ZMQ_POLLIN, 0}};
  const double wait = std::clamp(std::min(timeout_s, next_heartbeat_ - clock_()), 0.0, timeout_s);
  zmq::poll(items, 1, std::chrono::milliseconds(static_cast<long>(wait * 1000)));
  // Drain what is there, bounded so timers still run under load.
  for (int n = 0; n < 1000 && (items[0].revents & ZMQ_POLLIN); ++n) {
    auto routed = proto::receive_routed(socket_);
    if (routed.envelope) {
      on_message(routed.peer, *routed.envelope);
    } else {
      spdlog::warn("protocol error from {}: {}", proto::printable(routed.peer), routed.error);
      send(routed.peer, Command::Error, {}, {{"error", "protocol error: " + routed.error}, {"code", "bad_request"}});
    }
    if (!(socket_.get(zmq::sockopt::events) & ZMQ_POLLIN)) break;
  }
  const double now = clock_();
  if (now >= next_heartbeat_) {
    heartbeat();
    next_heartbeat_ = now + options_.heartbeat_s;
  }
  std::vector<std::string> dead;
  for (const auto& [peer, w] : workers_)
    if (w.expiry < now) dead.push_back(peer);
  for (const auto& peer : dead) lose_worker(peer, "worker went silent");
  dispatch();
}

void Broker::send(const std::string& peer, Command command, const std::string& job, json body) {
  proto::send_to(socket_, peer, {command, job, std::move(body)});
}

void Broker::on_message(const std::string& peer, const proto::Envelope& e) {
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

Broker::Worker& Broker::touch(const std::string& peer, const json& body) {
  auto [it, fresh] = workers_.try_emplace(peer);
  Worker& w = it->second;
  w.expiry = clock_() + options_.heartbeat_s * options_.liveness;
  if (fresh || body.contains("name")) {
    w.name = body.value("name", peer);
    w.host = body.value("host", std::string());
    w.threads = body.value("threads", 0);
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
}

void Broker::on_worker(const std::string& peer, const proto::Envelope& e) {
  const json& b = e.body;
  if (e.command == Command::Disconnect) {
    lose_worker(peer, "worker disconnected");
    return;
  }
  const bool fresh = !workers_.count(peer);
  Worker& w = touch(peer, b);
  const double now = clock_();
  switch (e.command) {
    case Command::Ready:
      if (w.replica) {
        // It has forgotten its replica (restarted): that attempt is lost.
        const auto state = store_.lose(*w.replica, "worker " + w.name + " restarted", options_.max_attempts, now);
        spdlog::warn("worker {} restarted during replica {}: {}", w.name, *w.replica, state);
        release(w);
      }
      if (std::find(idle_.begin(), idle_.end(), peer) == idle_.end()) idle_.push_back(peer);
      store_.worker_seen(w.name, w.host, w.threads, "idle", now);
      break;
    case Command::Heartbeat:
    case Command::Progress:
      if (fresh && (!b.contains("replica") || b["replica"].is_null())) {
        idle_.push_back(peer);  // an idle worker that knew the previous coordinator
        store_.worker_seen(w.name, w.host, w.threads, "idle", now);
      }
      if (b.contains("replica") && b["replica"].is_number_integer()) {
        const long long r = b["replica"].get<long long>();
        if (!w.replica && store_.adopt(r, w.name, now)) {
          spdlog::info("worker {} still computes replica {}: adopted", w.name, r);
          idle_.erase(std::remove(idle_.begin(), idle_.end(), peer), idle_.end());
        }
        if (!w.replica && store_.replica_state(r) == "running") {
          w.replica = r;
          w.job = e.job.empty() ? 0 : std::stoll(e.job);
        }
        if (e.command == Command::Progress && w.replica == r) {
          w.strain = b.value("strain", 0.0);
          w.strain_max = b.value("strain_max", 0.0);
        }
      }
      break;
    case Command::Result: {
      const long long r = b.at("replica").get<long long>();
      const json& result = b.at("result");
      if (const auto invalid = io::check_result(result); !invalid.empty()) {
        store_.store_failure(r, std::nullopt, "invalid result from worker " + w.name + ": " + invalid, now);
      } else {
        const auto outcome = store_.store_result(r, result, b.value("curve_csv", std::string()), w.name, now);
        if (outcome == Outcome::Duplicate) spdlog::info("replica {}: duplicate result from {} ignored", r, w.name);
        if (outcome == Outcome::Ignored) spdlog::info("replica {}: result from {} ignored (not active)", r, w.name);
      }
      send(peer, Command::Reply, e.job, {{"ack", r}});
      if (w.replica == r) release(w);
      break;
    }
    case Command::Failed: {
      const long long r = b.at("replica").get<long long>();
      if (b.value("kind", std::string()) != "cancelled") {
        const std::optional<long long> seed =
            b.contains("seed") ? std::optional<long long>(b["seed"].get<long long>()) : std::nullopt;
        store_.store_failure(r, seed, b.value("error", std::string("unknown error")), now);
        spdlog::warn("replica {} failed on {}: {}", r, w.name, b.value("error", std::string()));
      }
      send(peer, Command::Reply, e.job, {{"ack", r}});
      if (w.replica == r) release(w);
      break;
    }
    default:
      spdlog::warn("unexpected {} from worker {}", proto::command_name(e.command), w.name);
  }
}

void Broker::lose_worker(const std::string& peer, const std::string& reason) {
  auto it = workers_.find(peer);
  if (it == workers_.end()) return;
  Worker& w = it->second;
  const double now = clock_();
  if (w.replica) {
    const auto state = store_.lose(*w.replica, reason + " (" + w.name + ")", options_.max_attempts, now);
    spdlog::warn("{}: {} lost replica {} -> {}", reason, w.name, *w.replica, state);
  } else {
    spdlog::info("{}: {}", reason, w.name);
  }
  store_.worker_seen(w.name, w.host, w.threads, reason == "worker disconnected" ? "gone" : "lost", now);
  idle_.erase(std::remove(idle_.begin(), idle_.end(), peer), idle_.end());
  workers_.erase(it);
}

void Broker::heartbeat() {
  for (const auto& [peer, w] : workers_) send(peer, Command::Heartbeat);
}

void Broker::dispatch() {
  while (!idle_.empty()) {
    auto next = store_.next_queued(last_job_);
    if (!next) return;
    const std::string peer = idle_.front();
    idle_.pop_front();
    auto it = workers_.find(peer);
    if (it == workers_.end()) continue;
    Worker& w = it->second;
    const double now = clock_();
    store_.mark_running(next->replica, w.name, now, now + options_.heartbeat_s * options_.liveness);
    w.replica = next->replica;
    w.job = next->job;
    w.lease_written = now;
    last_job_ = next->job;
    send(peer, Command::Work, std::to_string(next->job),
         {{"replica", next->replica}, {"index", next->index}, {"job_seed", next->spec.at("seed")},
          {"attempt", next->attempt}, {"spec", next->spec}});
    spdlog::debug("replica {} (job {} #{}) -> {}", next->replica, next->job, next->index, w.name);
  }
}

}  // namespace powdem::server
