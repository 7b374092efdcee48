#pragma once
// The embedded local pool of `powdem run` and `powdem study run` (pool.cpp): a private
// coordinator and N local workers as child processes on an ipc:// endpoint, the database
// where the user says. One pool runs any number of jobs; they share its workers.
#include <memory>
#include <string>
#include <nlohmann/json.hpp>
#include "client.hpp"

namespace powdem::client {

class LocalPool {
 public:
  // `who` prefixes the messages ("powdem run"); the children's output goes to `log`.
  LocalPool(const std::string& db, int workers, int threads, const std::string& log, const std::string& who);
  ~LocalPool();
  LocalPool(const LocalPool&) = delete;
  LocalPool& operator=(const LocalPool&) = delete;

  // The first request: retried while the coordinator starts; a coordinator that exits
  // first (database not creatable, held by another coordinator) is reported at once with
  // its last log lines, not as "no answer".
  // `what` names the work in that message ("job", "study").
  nlohmann::json first_request(const std::string& op, const nlohmann::json& args, const std::string& what = "job");
  Connection& connection();
  // Throws ClientError naming the child (and the log) if one exited early.
  void check_children();
  // SIGINT or SIGTERM since the pool started.
  bool interrupted() const;
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A finished job's files: DIR/results.json, DIR/curves/replica-NNNN.csv and, for a test
// with a scalar strength, DIR/weibull.json. Returns the text lines `powdem run` prints:
// the job's end state, its Weibull summary (strengths in MPa) or, for a test without a
// strength (compact), the means of its headline columns.
std::string write_job_outputs(Connection& c, long long job, const nlohmann::json& status, const std::string& dir);

}  // namespace powdem::client
