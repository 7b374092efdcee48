#pragma once
// The powdem client: talks only to the coordinator (one request, one answer), except
// `sim`, which runs one replica in-process, and `run`, which starts a private pool.
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <nlohmann/json.hpp>
#include <zmq.hpp>
#include "powdem/proto/security.hpp"

namespace powdem::client {

// Exit codes (docs/SERVICE.md).
enum Exit : int {
  kOk = 0,
  kError = 1,        // runtime error
  kUsage = 2,        // bad arguments
  kBadSpec = 3,      // spec refused (locally or by the coordinator)
  kNotFound = 4,     // no such job
  kUnreachable = 5,  // no answer from the coordinator
  kFailed = 6,       // job finished with failed replicas
  kCancelled = 7,    // job cancelled
  kNotReady = 8,     // e.g. Weibull with fewer than 2 finished replicas
};

struct ClientError : std::runtime_error {
  ClientError(int c, const std::string& what) : std::runtime_error(what), code(c) {}
  int code;
};

struct ConnectionOptions {
  std::string server = "tcp://127.0.0.1:5555";
  long timeout_ms = 10000;
  std::string key_file, server_key_file;  // CURVE (both or neither)
};

class Connection {
 public:
  explicit Connection(const ConnectionOptions& options);
  // Sends {op, ...args}; returns the reply body or throws ClientError.
  nlohmann::json request(const std::string& op, nlohmann::json args = nlohmann::json::object());
  const std::string& server() const { return options_.server; }

 private:
  void reconnect();
  ConnectionOptions options_;
  zmq::context_t context_;
  std::optional<zmq::socket_t> socket_;
};

// Commands (commands.cpp, pool.cpp, sim.cpp). Each returns an exit code.
int cmd_submit(Connection& c, const std::string& spec_file, bool json_out);
// `submit --dry-run`: the estimate only (replicas, steps, particle-steps, memory, wall time).
int cmd_submit_dry_run(const std::string& spec_file, bool json_out);
int cmd_status(Connection& c, std::optional<long long> job, bool json_out);
int cmd_wait(Connection& c, long long job, bool json_out, double timeout_s);
int cmd_jobs(Connection& c, bool json_out);
int cmd_workers(Connection& c, bool json_out);
int cmd_results(Connection& c, long long job, bool json_out);
int cmd_weibull(Connection& c, long long job, bool json_out);
int cmd_curves(Connection& c, long long job, const std::string& out_dir, bool json_out);
int cmd_cancel(Connection& c, long long job, bool json_out);

struct RunOptions {
  std::string spec_file;
  int workers = 2, threads = 1;
  std::string db = "powdem.db";
  std::string out_dir;  // default ./powdem-job-ID
};
int cmd_run(const RunOptions& options);
int cmd_keygen(const std::string& base, bool force = false);

// Reads and checks a job spec file (commands.cpp). ClientError(kBadSpec) naming the file once:
// read_json_file's errors name it already, the schema's are prefixed with it. `edit` runs
// between reading and checking (sim --sample).
nlohmann::json read_spec_file(const std::string& file, const std::function<void(nlohmann::json&)>& edit = {});

// Waits for a job to end, drawing progress; returns its final status.
nlohmann::json wait_for(Connection& c, long long job, bool draw, double timeout_s);
// One progress line: a bar redrawn in place on a terminal, a plain line otherwise.
void draw_progress(const nlohmann::json& status, bool tty);
// A job status in an end state (done, failed, cancelled): nothing more will change.
bool job_ended(const nlohmann::json& status);
int exit_for_state(const nlohmann::json& status);
std::string weibull_text(const nlohmann::json& w);

}  // namespace powdem::client
