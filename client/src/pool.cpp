// `powdem run`: the embedded default. A private coordinator and N local workers as child
// processes on an ipc:// endpoint, the database in the current folder; runs one job to the
// end, prints the Weibull summary and where the results are, stops the children.
#include <fstream>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <thread>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>
#include "client.hpp"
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
      std::fprintf(stderr, "powdem run: cannot start %s\n", args[0]);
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

int cmd_run(const RunOptions& options) {
  const json spec = read_spec_file(options.spec_file);
  const std::string endpoint = "ipc://" + (fs::temp_directory_path() / ("powdem-run-" + std::to_string(::getpid()))).string();
  const std::string log = "powdem-run.log";
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  Children children;
  children.spawn({find_program("powdemd", "server"), "--bind", endpoint, "--db", options.db, "--heartbeat-ms", "500"}, log);
  for (int i = 0; i < options.workers; ++i)
    children.spawn({find_program("powdem-worker", "worker"), "--connect", endpoint, "--threads",
                    std::to_string(options.threads), "--heartbeat-ms", "500", "--name", "local-" + std::to_string(i + 1)},
                   log);
  std::fprintf(stderr, "powdem run: coordinator and %d workers on %s (database %s, log %s)\n", options.workers,
               endpoint.c_str(), options.db.c_str(), log.c_str());
  ConnectionOptions co;
  co.server = endpoint;
  co.timeout_ms = 2000;
  Connection c(co);
  long long job = 0;
  std::string gone;
  for (int attempt = 0;; ++attempt) {
    // A coordinator that could not start (database not creatable, held by another
    // coordinator) is reported at once with its last log lines, not as "no answer".
    if (children.any_exited(gone)) {
      const std::string why = last_lines(log, 2);
      children.stop();
      throw ClientError(kError, gone + " exited before the job was submitted: " + why + " (see " + log + ")");
    }
    try {
      job = c.request("submit", {{"spec", spec}})["job"].get<long long>();
      break;
    } catch (const ClientError& e) {
      if (e.code != kUnreachable || attempt >= 10) throw;
    }
  }
  std::fprintf(stderr, "powdem run: job %lld, %d replicas\n", job, spec.value("replicas", 1));
  json status;
  std::string last_line;
  const bool tty = ::isatty(STDERR_FILENO);
  while (true) {
    if (g_interrupted) {
      c.request("cancel", {{"job", job}});
      std::fprintf(stderr, "\npowdem run: interrupted, job %lld cancelled\n", job);
      return kCancelled;
    }
    if (children.any_exited(gone)) throw ClientError(kError, gone + " exited early: see " + log);
    status = c.request("status", {{"job", job}});
    const bool finished = status["state"] != "queued" && status["state"] != "running";
    const std::string line = status["state"].get<std::string>() + std::to_string(status["done"].get<long long>()) +
                             "/" + std::to_string(status["failed"].get<long long>());
    if (tty || line != last_line || finished) draw_progress(status, tty);
    last_line = line;
    if (finished) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  if (tty) std::fprintf(stderr, "\n");
  const fs::path out = options.out_dir.empty() ? fs::path("powdem-job-" + std::to_string(job)) : fs::path(options.out_dir);
  fs::create_directories(out / "curves");
  const json results = c.request("results", {{"job", job}})["replicas"];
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
  std::printf("job %lld: %s, %lld/%lld replicas done, %lld failed\n", job, status["state"].get<std::string>().c_str(),
              status["done"].get<long long>(), status["replicas"].get<long long>(), status["failed"].get<long long>());
  try {
    const json w = c.request("weibull", {{"job", job}});
    write_file(out / "weibull.json", w.dump(2) + "\n");
    std::printf("%s\n", weibull_text(w).c_str());
  } catch (const ClientError& e) {
    std::printf("no Weibull fit: %s\n", e.what());
  }
  children.stop();
  std::printf("results: %s/results.json, %s/curves/, database %s (sqlite3 %s \"SELECT * FROM finished_replicas WHERE job_id=%lld\")\n",
              out.c_str(), out.c_str(), options.db.c_str(), options.db.c_str(), job);
  return exit_for_state(status);
}

}  // namespace powdem::client
