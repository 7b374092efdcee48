// powdem-coordinator-bench: the coordinator's cost per replica. A real broker (powdem_server:
// the poll loop and the SQLite store, WAL, in a temporary folder) serves one scripted worker
// over a real ipc:// socket; every replica costs nothing to compute, so the time per replica
// is the round trip READY -> WORK -> RESULT -> ack plus its two SQLite transactions.
//
//   powdem-coordinator-bench [--replicas 500] [--json]
//
// docs/BENCHMARKS.md ("Service overhead") quotes its figure. It replaces the service test
// Load.CoordinatorOverheadPerReplica, which timed the same loop but could only assert that
// the replicas finished.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <unistd.h>
#include <zmq.hpp>
#include "broker.hpp"
#include "powdem/proto/envelope.hpp"

using namespace powdem;
using nlohmann::json;
using proto::Command;

namespace {

json small_spec(int replicas) {
  return {{"name", "coordinator-bench"}, {"test", "crush"}, {"bond_state", "agglomerate"}, {"diameter", 1e-7},
          {"particles", 300}, {"replicas", replicas}, {"seed", 5}, {"sample", {{"packing_particles", 2000}}}};
}

// The smallest result schemas/result.schema.json accepts.
json fake_result(const json& work) {
  return {{"test", "crush"}, {"seed", work["index"].get<long long>() + 1000}, {"steps", 100}, {"wall_seconds", 0.0},
          {"particle_steps_per_second", 0.0}, {"particles", 300}, {"quasi_static", {{"ok", true}}},
          {"guards", {{"max_overlap", 0.01}, {"escaped", 0}}}, {"numerics_used", json::object()},
          {"spec", json::object()},
          {"crush", {{"strength", 1e6}, {"strain_at_strength", 0.01}, {"behaviour", "agglomerate"}, {"fragments", 1}}}};
}

// Next message of `command` within timeout_s, answering heartbeats meanwhile.
std::optional<proto::Envelope> expect(zmq::socket_t& s, Command command, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    auto e = proto::receive(s, 50);
    if (!e) continue;
    if (e->command == Command::Heartbeat) proto::send(s, {Command::Heartbeat, {}, {{"replica", nullptr}}});
    if (e->command == command) return e;
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"powdem-coordinator-bench: coordinator round trip per replica (zero-cost replicas)"};
  int replicas = 500;
  bool as_json = false;
  app.add_option("--replicas", replicas, "replicas of the one job")->check(CLI::Range(1, 100000))->capture_default_str();
  app.add_flag("--json", as_json, "print one JSON object");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);

  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("powdem-coordinator-bench-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string endpoint = "ipc://" + (dir / "socket").string();
  int code = 0;
  {
    zmq::context_t context;
    server::Store store((dir / "bench.db").string());
    server::BrokerOptions options;
    options.bind = endpoint;
    server::Broker broker(context, store, options);
    std::atomic<bool> stop{false};
    std::thread loop([&] { broker.run(stop); });

    zmq::socket_t client(context, zmq::socket_type::dealer), worker(context, zmq::socket_type::dealer);
    client.set(zmq::sockopt::linger, 0);
    worker.set(zmq::sockopt::linger, 0);
    worker.set(zmq::sockopt::routing_id, std::string("bench"));
    client.connect(endpoint);
    worker.connect(endpoint);
    proto::send(client, {Command::Request, {}, {{"op", "submit"}, {"spec", small_spec(replicas)}}});
    const auto submitted = proto::receive(client, 10000);
    if (!submitted || submitted->command != Command::Reply) {
      std::fprintf(stderr, "powdem-coordinator-bench: submit refused: %s\n", submitted ? submitted->body.dump().c_str() : "no answer");
      code = 1;
    } else {
      const json hello = {{"name", "bench"}, {"host", "bench"}, {"threads", 1}};
      int done = 0;
      const auto start = std::chrono::steady_clock::now();
      proto::send(worker, {Command::Ready, {}, hello});
      while (done < replicas) {
        auto work = expect(worker, Command::Work, 10);
        if (!work) break;
        proto::send(worker, {Command::Result, work->job,
                             {{"replica", work->body["replica"]}, {"result", fake_result(work->body)},
                              {"curve_csv", "strain,stress\n0,0\n0.01,1000000\n"}}});
        if (!expect(worker, Command::Reply, 10)) break;
        ++done;
        proto::send(worker, {Command::Ready, {}, hello});
      }
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (done < replicas) {
        std::fprintf(stderr, "powdem-coordinator-bench: only %d of %d replicas stored\n", done, replicas);
        code = 1;
      } else if (as_json) {
        std::printf("%s\n", json{{"replicas", replicas}, {"seconds", seconds}, {"ms_per_replica", 1000 * seconds / replicas}}
                                .dump().c_str());
      } else {
        std::printf("coordinator round trip per replica (READY -> WORK -> RESULT -> ack, one worker, %d replicas): "
                    "%.3f ms\n", replicas, 1000 * seconds / replicas);
      }
    }
    stop = true;
    loop.join();
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  return code;
}
