#include "harness.hpp"
#include <csignal>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <poll.h>
#include <sqlite3.h>
#include <stdexcept>
#include <sys/wait.h>
#include <unistd.h>

namespace powdem::test {

using nlohmann::json;

namespace {
[[noreturn]] void exec_child(const std::vector<std::string>& argv, const std::map<std::string, std::string>& env) {
  for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  ::execv(args[0], args.data());
  ::_exit(127);
}

int decode_status(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status); }
}  // namespace

Process::Process(const std::vector<std::string>& argv, const std::string& log,
                 const std::map<std::string, std::string>& env) {
  pid_ = ::fork();
  if (pid_ == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    ::dup2(fd, STDOUT_FILENO);
    ::dup2(fd, STDERR_FILENO);
    exec_child(argv, env);
  }
}

Process& Process::operator=(Process&& other) noexcept {
  if (this != &other) {
    this->~Process();
    pid_ = other.pid_;
    other.pid_ = -1;
  }
  return *this;
}

Process::~Process() {
  if (pid_ > 0 && running()) {
    ::kill(pid_, SIGKILL);
    int status;
    ::waitpid(pid_, &status, 0);
  }
  pid_ = -1;
}

void Process::signal(int sig) const {
  if (pid_ > 0) ::kill(pid_, sig);
}

std::optional<int> Process::wait(double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (pid_ > 0) {
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return decode_status(status);
    }
    if (std::chrono::steady_clock::now() > end) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return std::nullopt;
}

bool Process::running() {
  if (pid_ <= 0) return false;
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    pid_ = -1;
    return false;
  }
  return true;
}

Output run(const std::vector<std::string>& argv, const std::map<std::string, std::string>& env,
           const std::string& cwd) {
  int out_pipe[2], err_pipe[2];
  if (::pipe(out_pipe) != 0 || ::pipe(err_pipe) != 0) throw std::runtime_error("pipe");
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out_pipe[1], STDOUT_FILENO);
    ::dup2(err_pipe[1], STDERR_FILENO);
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    if (!cwd.empty() && ::chdir(cwd.c_str()) != 0) ::_exit(126);
    exec_child(argv, env);
  }
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  Output o;
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  int open_fds = 2;
  char buffer[4096];
  while (open_fds > 0) {
    ::poll(fds, 2, 1000);
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP))) continue;
      const ssize_t n = ::read(fds[i].fd, buffer, sizeof buffer);
      if (n <= 0) {
        ::close(fds[i].fd);
        fds[i].fd = -1;
        --open_fds;
      } else {
        (i == 0 ? o.out : o.err).append(buffer, static_cast<std::size_t>(n));
      }
    }
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  o.code = decode_status(status);
  return o;
}

TempDir::TempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "powdem-svc-XXXXXX").string();
  if (!::mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp");
  path_ = pattern;
}
TempDir::~TempDir() {
  if (!std::getenv("POWDEM_KEEP_TEST_DIRS")) std::filesystem::remove_all(path_);
}
std::string TempDir::write(const std::string& name, const std::string& text) const {
  std::ofstream(file(name)) << text;
  return file(name);
}

std::string free_tcp_endpoint() {
  zmq::context_t context;
  zmq::socket_t s(context, zmq::socket_type::router);
  s.bind("tcp://127.0.0.1:*");
  std::string endpoint = s.get(zmq::sockopt::last_endpoint);
  s.close();
  return endpoint;
}

namespace {
template <class F>
void query(const std::string& db, const std::string& sql, F&& on_row) {
  sqlite3* handle = nullptr;
  if (sqlite3_open_v2(db.c_str(), &handle, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK)
    throw std::runtime_error(db + ": cannot open");
  sqlite3_busy_timeout(handle, 5000);
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v2(handle, sql.c_str(), -1, &stmt, nullptr) != SQLITE_OK) {
    const std::string e = sqlite3_errmsg(handle);
    sqlite3_close(handle);
    throw std::runtime_error(e + " in " + sql);
  }
  if (sqlite3_step(stmt) == SQLITE_ROW) on_row(stmt);
  sqlite3_finalize(stmt);
  sqlite3_close(handle);
}
}  // namespace

long long query_int(const std::string& db, const std::string& sql) {
  long long v = -1;
  query(db, sql, [&](sqlite3_stmt* s) { v = sqlite3_column_int64(s, 0); });
  return v;
}

std::string query_text(const std::string& db, const std::string& sql) {
  std::string v;
  query(db, sql, [&](sqlite3_stmt* s) {
    if (auto* t = sqlite3_column_text(s, 0)) v = reinterpret_cast<const char*>(t);
  });
  return v;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

Coordinator::Coordinator(const TempDir& dir, std::vector<std::string> extra_args)
    : endpoint(free_tcp_endpoint()), db(dir.file("powdem.db")), log(dir.file("powdemd.log")),
      extra(std::move(extra_args)) {
  start();
}

void Coordinator::start() {
  std::vector<std::string> argv = {POWDEMD_PATH, "--bind", endpoint, "--db", db};
  argv.insert(argv.end(), extra.begin(), extra.end());
  process = Process(argv, log);
}

void Coordinator::kill9() {
  process.signal(SIGKILL);
  process.wait(5);
}

RawClient::RawClient(const std::string& endpoint, const proto::KeyPair* key, const std::string& server_key)
    : socket_(context_, zmq::socket_type::dealer) {
  socket_.set(zmq::sockopt::linger, 0);
  if (key) proto::make_curve_client(socket_, *key, server_key);
  socket_.connect(endpoint);
}

std::optional<proto::Envelope> RawClient::request(const json& body, long timeout_ms) {
  proto::send(socket_, {proto::Command::Request, {}, body});
  return receive(timeout_ms);
}

void RawClient::send_raw(const std::vector<std::string>& frames) {
  for (std::size_t i = 0; i < frames.size(); ++i)
    socket_.send(zmq::buffer(frames[i]), i + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
}

std::optional<proto::Envelope> RawClient::receive(long timeout_ms) { return proto::receive(socket_, timeout_ms); }

bool eventually(const std::function<bool()>& condition, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

bool wait_ready(const std::string& endpoint, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    RawClient c(endpoint);
    if (c.request({{"op", "jobs"}}, 200)) return true;
  }
  return false;
}

ScriptedWorker::ScriptedWorker(const std::string& endpoint, const std::string& name, const proto::KeyPair* key,
                               const std::string& server_key)
    : name_(name), socket_(context_, zmq::socket_type::dealer) {
  socket_.set(zmq::sockopt::linger, 0);
  socket_.set(zmq::sockopt::routing_id, name);
  if (key) proto::make_curve_client(socket_, *key, server_key);
  socket_.connect(endpoint);
}

void ScriptedWorker::send(proto::Command command, const std::string& job, json body, std::string payload) {
  proto::send(socket_, {command, job, std::move(body), std::move(payload)});
}

std::optional<proto::Envelope> ScriptedWorker::expect(proto::Command command, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    auto e = proto::receive(socket_, 50);
    if (!e) continue;
    if (e->command == proto::Command::Heartbeat) {
      send(proto::Command::Heartbeat, {}, {{"replica", nullptr}});
      if (command != proto::Command::Heartbeat) continue;
    }
    if (e->command == command) return e;
  }
  return std::nullopt;
}

void ScriptedWorker::result(const proto::Envelope& work, double strength) {
  json result = fake_result(work.body["index"].get<long long>() + 1000, strength);
  result["quasi_static"]["ok"] = work.body["index"].get<long long>() != 0;  // replica 0 flags itself
  send(proto::Command::Result, work.job,
       {{"replica", work.body["replica"]}, {"result", result}, {"curve_csv", "strain,stress\n0,0\n0.01," +
                                                                                std::to_string(strength) + "\n"}});
}

json fake_result(long long seed, double strength) {
  return {{"test", "crush"}, {"seed", seed}, {"steps", 100}, {"wall_seconds", 0.0}, {"particle_steps_per_second", 0.0},
          {"particles", 300}, {"quasi_static", {{"ok", true}}}, {"guards", {{"max_overlap", 0.01}, {"escaped", 0}}},
          {"numerics_used", json::object()}, {"spec", json::object()},
          {"crush", {{"strength", strength}, {"strain_at_strength", 0.01}, {"behaviour", "agglomerate"},
                     {"fragments", 1}, {"relative_density", 0.62}, {"coordination", 5.5}}}};
}

json small_spec(int replicas, const std::string& name) {
  return {{"name", name},
          {"test", "crush"},
          {"bond_state", "agglomerate"},
          {"diameter", 1e-7},
          {"particles", 300},
          {"replicas", replicas},
          {"seed", 5},
          {"crush", {{"strain_max", 0.05}, {"numerics", {{"stop_at_strength", true}}}}},
          {"sample", {{"packing_particles", 2000}}},
          {"numerics", {{"preset", "fast"}, {"curve_points", 50}}}};
}

}  // namespace powdem::test
