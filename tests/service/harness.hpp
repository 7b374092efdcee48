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
#include <thread>
#include <vector>
#include <gtest/gtest.h>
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
  void send(proto::Command command, const std::string& job = {}, nlohmann::json body = nlohmann::json::object(),
            std::string payload = {});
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

// A coordinator on a fresh database with real workers that share the suite's packing cache,
// and the client pointed at it (heartbeats every kPoolBeat ms).
inline constexpr const char* kPoolBeat = "200";
struct Pool {
  TempDir dir;
  Coordinator co{dir, {"--heartbeat-ms", kPoolBeat, "--liveness", "5"}};
  std::vector<Process> workers;
  Pool() { EXPECT_TRUE(wait_ready(co.endpoint, 10)); }
  Process& add_worker(const std::string& name, const std::vector<std::string>& extra = {},
                      std::map<std::string, std::string> env = {}) {
    std::vector<std::string> argv{POWDEM_WORKER_PATH, "--connect", co.endpoint, "--threads", "1",
                                  "--heartbeat-ms", kPoolBeat, "--name", name};
    argv.insert(argv.end(), extra.begin(), extra.end());
    env.emplace("POWDEM_CACHE", POWDEM_TEST_CACHE);
    workers.emplace_back(argv, dir.file(name + ".log"), env);
    return workers.back();
  }
  Output client(std::vector<std::string> args) const {
    args.insert(args.begin(), {POWDEM_PATH, "--server", co.endpoint});
    return run(args);
  }
  long long submit(const nlohmann::json& spec) {
    const Output o = client({"submit", dir.write("spec.json", spec.dump()), "--json"});
    EXPECT_EQ(o.code, 0) << o.err;
    return o.code == 0 ? nlohmann::json::parse(o.out)["job"].get<long long>() : -1;
  }
  bool wait_for(const std::string& sql, long long at_least, double timeout_s) const {
    for (double t = 0; t < timeout_s; t += 0.1) {
      if (query_int(co.db, sql) >= at_least) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  std::string logs() const {
    std::string all = "--- powdemd\n" + read_file(co.log);
    for (const auto& f : std::filesystem::directory_iterator(dir.path()))
      if (f.path().extension() == ".log" && f.path().string() != co.log)
        all += "--- " + f.path().filename().string() + "\n" + read_file(f.path().string());
    return all;
  }
};

}  // namespace powdem::test
