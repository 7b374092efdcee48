#pragma once
// Service-test harness: real processes (fork/exec of the built binaries), real sockets on
// loopback, the real database file. A ScriptedWorker is a real protocol peer driven by the
// test, for cases real workers cannot produce on demand (a result sent twice, silence).
#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <optional>
#include <string>
#include <vector>
#include <nlohmann/json.hpp>
#include <zmq.hpp>
#include <sys/types.h>
#include "powdem/proto/envelope.hpp"
#include "powdem/proto/security.hpp"
#include "service_paths.hpp"

namespace powdem::test {

class Process {
 public:
  Process() = default;
  // Starts argv[0] with its output appended to `log`.
  Process(const std::vector<std::string>& argv, const std::string& log,
          const std::map<std::string, std::string>& env = {});
  Process(Process&& other) noexcept : pid_(other.pid_) { other.pid_ = -1; }
  Process& operator=(Process&& other) noexcept;
  ~Process();
  void signal(int sig) const;
  // Exit code (128+signal if killed), or nullopt if still running after timeout_s.
  std::optional<int> wait(double timeout_s);
  bool running();
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
};

struct Output {
  int code = -1;
  std::string out, err;
};
// Runs a command to the end, capturing stdout and stderr.
Output run(const std::vector<std::string>& argv, const std::map<std::string, std::string>& env = {},
           const std::string& cwd = {});

class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  std::string write(const std::string& name, const std::string& text) const;

 private:
  std::string path_;
};

std::string free_tcp_endpoint();
// One integer from a query on the database file (read only).
long long query_int(const std::string& db, const std::string& sql);
std::string query_text(const std::string& db, const std::string& sql);
std::string read_file(const std::string& path);

// A coordinator on a fresh endpoint and database in `dir`.
struct Coordinator {
  std::string endpoint, db, log;
  std::vector<std::string> extra;
  Process process;
  Coordinator(const TempDir& dir, std::vector<std::string> extra_args = {});
  void start();
  void kill9();
};

// A client talking the wire protocol directly (for malformed input).
class RawClient {
 public:
  explicit RawClient(const std::string& endpoint, const proto::KeyPair* key = nullptr,
                     const std::string& server_key = {});
  std::optional<proto::Envelope> request(const nlohmann::json& body, long timeout_ms = 5000);
  void send_raw(const std::vector<std::string>& frames);
  std::optional<proto::Envelope> receive(long timeout_ms);

 private:
  zmq::context_t context_;
  zmq::socket_t socket_;
};
// Polls `condition` every 20 ms until it holds (true) or timeout_s passes (false): a test
// waits for the state it expects, never for a guessed duration.
bool eventually(const std::function<bool()>& condition, double timeout_s);
// Waits until the coordinator answers a request.
bool wait_ready(const std::string& endpoint, double timeout_s);

class ScriptedWorker {
 public:
  ScriptedWorker(const std::string& endpoint, const std::string& name, const proto::KeyPair* key = nullptr,
                 const std::string& server_key = {});
  void send(proto::Command command, const std::string& job = {}, nlohmann::json body = nlohmann::json::object());
  void ready() { send(proto::Command::Ready, {}, {{"name", name_}, {"host", "test"}, {"threads", 1}}); }
  // The next message that is not a HEARTBEAT (answering heartbeats meanwhile).
  std::optional<proto::Envelope> expect(proto::Command command, double timeout_s);
  void result(const proto::Envelope& work, double strength);

 private:
  std::string name_;
  zmq::context_t context_;
  zmq::socket_t socket_;
};

nlohmann::json small_spec(int replicas, const std::string& name = "small");
// The smallest valid crush result (schemas/result.schema.json): the common core and the
// crush block's headline fields.
nlohmann::json fake_result(long long seed, double strength);

}  // namespace powdem::test
