// `powdem run`: the embedded default. A private coordinator and N local workers as child
// processes on an ipc:// endpoint (LocalPool, pool.hpp), the database in the current
// folder; runs one job to the end, prints the Weibull summary (or the headline means of a
// test without a strength) and where the results are, stops the children. `powdem study
// run` (study.cpp) runs a whole study on one such pool.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <optional>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <thread>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>
#include "client.hpp"
#include "headline.hpp"
#include "pool.hpp"
#include "report_data.hpp"
#include "powdem/io/spec.hpp"
#include "powdem/io/text_file.hpp"

namespace powdem::client {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_interrupted{false};
void on_interrupt(int) { g_interrupted = true; }

// powdemd / powdem-worker: beside this executable, else in the build tree's sibling
// folders (server/, worker/), else on PATH.
std::string find_program(const std::string& name, const std::string& build_dir) {
  const fs::path self = fs::read_symlink("/proc/self/exe").parent_path();
  for (const fs::path& p : {self / name, self.parent_path() / build_dir / name})
    if (fs::exists(p)) return p.string();
  return name;
}

class Children {
 public:
  ~Children() { stop(); }
  void spawn(const std::vector<std::string>& argv, const std::string& log) {
    const pid_t pid = ::fork();
    if (pid < 0) throw ClientError(kError, "fork failed");
    if (pid == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, STDOUT_FILENO);
        ::dup2(fd, STDERR_FILENO);
      }
      ::setpgid(0, 0);  // a terminal's Ctrl-C reaches us only; we stop the children
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execvp(args[0], args.data());
      std::fprintf(stderr, "powdem: cannot start %s\n", args[0]);
      ::_exit(127);
    }
    pids_.push_back(pid);
  }
  bool any_exited(std::string& which) {
    for (std::size_t i = 0; i < pids_.size(); ++i) {
      int status = 0;
      if (pids_[i] > 0 && ::waitpid(pids_[i], &status, WNOHANG) == pids_[i]) {
        which = i == 0 ? "powdemd" : "powdem-worker " + std::to_string(i);
        pids_[i] = -1;
        return true;
      }
    }
    return false;
  }
  // Workers first (they finish and leave), then the coordinator; SIGKILL after a grace.
  void stop() {
    for (std::size_t n = pids_.size(); n-- > 0;) {
      if (pids_[n] <= 0) continue;
      ::kill(pids_[n], SIGTERM);
      int status = 0;
      for (int t = 0; t < 100 && ::waitpid(pids_[n], &status, WNOHANG) == 0; ++t)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (::waitpid(pids_[n], &status, WNOHANG) == 0) {
        ::kill(pids_[n], SIGKILL);
        ::waitpid(pids_[n], &status, 0);
      }
      pids_[n] = -1;
    }
  }

 private:
  std::vector<pid_t> pids_;
};

void write_file(const fs::path& path, const std::string& text) {
  try {
    io::write_text_file(path.string(), text);
  } catch (const std::runtime_error& e) {
    throw ClientError(kError, e.what());
  }
}

// The last `n` error lines of a log file (the last lines if it has none), joined by " | ",
// for an error message.
std::string last_lines(const std::string& path, std::size_t n) {
  std::ifstream in(path);
  std::vector<std::string> lines, errors;
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    lines.push_back(line);
    if (line.find("[error]") != std::string::npos) errors.push_back(line);
  }
  if (!errors.empty()) lines = errors;
  std::string out;
  for (std::size_t i = lines.size() > n ? lines.size() - n : 0; i < lines.size(); ++i)
    out += (out.empty() ? "" : " | ") + lines[i];
  return out.empty() ? "(empty log)" : out;
}

}  // namespace

struct LocalPool::Impl {
  std::string endpoint, log, who;
  Children children;
  std::optional<Connection> connection;
};

LocalPool::LocalPool(const std::string& db, int workers, int threads, const std::string& log, const std::string& who)
    : impl_(std::make_unique<Impl>()) {
  auto& s = *impl_;
  s.endpoint = "ipc://" + (fs::temp_directory_path() / ("powdem-run-" + std::to_string(::getpid()))).string();
  s.log = log;
  s.who = who;
  g_interrupted = false;
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  s.children.spawn({find_program("powdemd", "server"), "--bind", s.endpoint, "--db", db, "--heartbeat-ms", "500"}, log);
  for (int i = 0; i < workers; ++i)
    s.children.spawn({find_program("powdem-worker", "worker"), "--connect", s.endpoint, "--threads",
                      std::to_string(threads), "--heartbeat-ms", "500", "--name", "local-" + std::to_string(i + 1)},
                     log);
  std::fprintf(stderr, "%s: coordinator and %d workers on %s (database %s, log %s)\n", who.c_str(), workers,
               s.endpoint.c_str(), db.c_str(), log.c_str());
  ConnectionOptions co;
  co.server = s.endpoint;
  co.timeout_ms = 2000;
  s.connection.emplace(co);
}

LocalPool::~LocalPool() { stop(); }

json LocalPool::first_request(const std::string& op, const json& args, const std::string& what) {
  auto& s = *impl_;
  std::string gone;
  for (int attempt = 0;; ++attempt) {
    if (s.children.any_exited(gone)) {
      const std::string why = last_lines(s.log, 2);
      s.children.stop();
      throw ClientError(kError, gone + " exited before the " + what + " was submitted: " + why + " (see " + s.log + ")");
    }
    try {
      return s.connection->request(op, args);
    } catch (const ClientError& e) {
      if (e.code != kUnreachable || attempt >= 10) throw;
    }
  }
}

Connection& LocalPool::connection() { return *impl_->connection; }

void LocalPool::check_children() {
  std::string gone;
  if (impl_->children.any_exited(gone)) throw ClientError(kError, gone + " exited early: see " + impl_->log);
}

bool LocalPool::interrupted() const { return g_interrupted; }

void LocalPool::stop() { impl_->children.stop(); }

std::string write_job_outputs(Connection& c, long long job, const json& status, const std::string& dir) {
  const fs::path out(dir);
  fs::create_directories(out / "curves");
  const json reply = c.request("results", {{"job", job}});
  const json& results = reply["replicas"];
  write_file(out / "results.json", results.dump(2) + "\n");
  // The reply is a named object: `for (x : c.request(...)["curves"])` iterated a reference
  // into a temporary that died at the end of the range initialiser (a range-for extends the
  // lifetime of a temporary bound directly, not of one a member access reaches through),
  // so curves/ stayed empty whatever the database held.
  const json curves = c.request("curves", {{"job", job}});
  for (const auto& x : curves.at("curves")) {
    char name[64];
    std::snprintf(name, sizeof name, "replica-%04lld.csv", x["index"].get<long long>());
    write_file(out / "curves" / name, x["csv"].get<std::string>());
  }
  char line[256];
  std::snprintf(line, sizeof line, "job %lld: %s, %lld/%lld replicas done, %lld failed\n", job,
                status["state"].get<std::string>().c_str(), status["done"].get<long long>(),
                status["replicas"].get<long long>(), status["failed"].get<long long>());
  std::string text = line;
  std::vector<std::string> columns;
  for (const auto& col : reply.value("columns", json::array())) columns.push_back(col.get<std::string>());
  if (std::find(columns.begin(), columns.end(), "strength") != columns.end()) {
    try {
      const json w = c.request("weibull", {{"job", job}});
      write_file(out / "weibull.json", w.dump(2) + "\n");
      text += weibull_text(w) + "\n";
    } catch (const ClientError& e) {
      text += std::string("no Weibull fit: ") + e.what() + "\n";
    }
    return text;
  }
  // A test without a scalar strength (compact): the mean of each numeric headline column
  // over the finished replicas, stresses in MPa.
  const HeadlineMeans h = headline_means(reply);
  text += "job " + std::to_string(job) + ": " + reply.value("test", std::string("this test")) +
          " has no scalar strength (no Weibull fit); means over " + std::to_string(h.done) + " finished replicas: " +
          headline_text(h.means, h.columns) + "\n";
  return text;
}

int cmd_run(const RunOptions& options) {
  const json spec = read_spec_file(options.spec_file);
  LocalPool pool(options.db, options.workers, options.threads, "powdem-run.log", "powdem run");
  Connection& c = pool.connection();
  const long long job = pool.first_request("submit", {{"spec", spec}})["job"].get<long long>();
  std::fprintf(stderr, "powdem run: job %lld, %d replicas\n", job, spec.value("replicas", 1));
  json status;
  std::string last_line;
  const bool tty = ::isatty(STDERR_FILENO);
  while (true) {
    if (pool.interrupted()) {
      c.request("cancel", {{"job", job}});
      std::fprintf(stderr, "\npowdem run: interrupted, job %lld cancelled\n", job);
      return kCancelled;
    }
    pool.check_children();
    status = c.request("status", {{"job", job}});
    const bool finished = job_ended(status);
    const std::string line = status["state"].get<std::string>() + std::to_string(status["done"].get<long long>()) +
                             "/" + std::to_string(status["failed"].get<long long>());
    if (tty || line != last_line || finished) draw_progress(status, tty);
    last_line = line;
    if (finished) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  if (tty) std::fprintf(stderr, "\n");
  const std::string out = options.out_dir.empty() ? "powdem-job-" + std::to_string(job) : options.out_dir;
  std::fputs(write_job_outputs(c, job, status, out).c_str(), stdout);
  pool.stop();
  std::printf("results: %s/results.json, %s/curves/, database %s (sqlite3 %s \"SELECT * FROM finished_replicas WHERE job_id=%lld\")\n",
              out.c_str(), out.c_str(), options.db.c_str(), options.db.c_str(), job);
  return exit_for_state(status);
}

}  // namespace powdem::client
