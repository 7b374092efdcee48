// `powdem sim --checkpoint-every` killed with SIGKILL mid-compaction, then `--resume`: the
// resumed run finishes with the curve.csv and result.json (timings aside) of an
// uninterrupted run, and the checkpoint on disk is the last one the killed process announced
// (nothing older, nothing torn): what was lost is the work since it, less than one interval.
// The sim's stderr is a pseudo-terminal, so that it prints its progress line (the step count
// every 100 steps) as on a user's terminal: the step reached at the kill is read from it.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <poll.h>
#include <regex>
#include <sstream>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include "powdem/io/replica.hpp"
#include "powdem/io/spec.hpp"
#include "regression_fixture.hpp"

using namespace powdem;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

json spec_json() { return regression::compact_spec_json(8, 100, 0.45); }

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

using io::without_timings;

// Runs `powdem args...` with stdout to `out` and stderr to `err_fd`; returns the pid.
pid_t spawn(const std::vector<std::string>& args, const fs::path& out, int err_fd) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(o, STDOUT_FILENO);
    ::dup2(err_fd, STDERR_FILENO);
    ::setenv("POWDEM_CACHE", regression::cache_dir().c_str(), 1);
    ::setenv("OMP_NUM_THREADS", "1", 1);
    std::vector<char*> argv{const_cast<char*>(POWDEM_BINARY)};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(POWDEM_BINARY, argv.data());
    ::_exit(127);
  }
  return pid;
}

}  // namespace

TEST(CheckpointProcess, KilledCompactionResumesToTheSameCurve) {
  const fs::path dir = fs::temp_directory_path() / ("powdem-ckpt-kill-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "out");
  const json spec = spec_json();
  std::ofstream(dir / "spec.json") << spec.dump(2);

  // The uninterrupted run, in this process, with the seed `powdem sim` gives replica 0.
  ::setenv("POWDEM_CACHE", regression::cache_dir().c_str(), 1);
  json replica = spec;
  replica["seed"] = io::replica_seed(regression::kSeed, 0);
  const io::ReplicaOutput ref = io::run_replica(replica, {"", 1});

  // The sim under a pseudo-terminal for stderr, checkpoints every 0.5 s.
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(::grantpt(master), 0);
  ASSERT_EQ(::unlockpt(master), 0);
  const int slave = ::open(::ptsname(master), O_RDWR | O_NOCTTY);
  ASSERT_GE(slave, 0);
  const double every = 0.5;
  const pid_t pid = spawn({"sim", (dir / "spec.json").string(), "--out", (dir / "out").string(), "--checkpoint-every",
                           std::to_string(every)},
                          dir / "stdout.txt", slave);
  ::close(slave);

  // Read its stderr: "checkpoint: step N, ..." lines and "(N steps)" progress. Kill it once
  // two checkpoints of the compaction stage have been written and it has gone on past the
  // last one by a few hundred steps.
  const std::regex ck_re(R"(checkpoint: step (\d+),)"), progress_re(R"(\((\d+) steps\))");
  std::string text;
  std::vector<long long> ck_steps;
  long long progress_step = 0, killed_at = -1;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(240)) {
    pollfd p{master, POLLIN, 0};
    if (::poll(&p, 1, 100) > 0) {
      char buf[4096];
      const ssize_t n = ::read(master, buf, sizeof buf);
      if (n <= 0) break;  // the child exited
      text.append(buf, std::size_t(n));
    }
    ck_steps.clear();
    for (std::sregex_iterator it(text.begin(), text.end(), ck_re), end; it != end; ++it)
      ck_steps.push_back(std::stoll((*it)[1]));
    for (std::sregex_iterator it(text.begin(), text.end(), progress_re), end; it != end; ++it)
      progress_step = std::stoll((*it)[1]);
    // The first checkpoint is the packed volume element (step 0 of the compaction).
    if (ck_steps.size() >= 3 && progress_step > ck_steps.back() + 300) {
      ::kill(pid, SIGKILL);
      killed_at = progress_step;
      break;
    }
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  // What it wrote before dying.
  for (int k = 0; k < 20; ++k) {
    pollfd p{master, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) break;
    char buf[4096];
    const ssize_t n = ::read(master, buf, sizeof buf);
    if (n <= 0) break;
    text.append(buf, std::size_t(n));
  }
  ::close(master);
  ck_steps.clear();
  for (std::sregex_iterator it(text.begin(), text.end(), ck_re), end; it != end; ++it)
    ck_steps.push_back(std::stoll((*it)[1]));
  ASSERT_GE(killed_at, 0) << "the sim ended before it could be killed; its stderr:\n" << text;
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  EXPECT_FALSE(fs::exists(dir / "out" / "result.json"));

  // The file holds the last checkpoint announced, whole; what was lost is the steps since it,
  // done within one interval (another checkpoint would have been due otherwise): fewer than
  // the most steps any interval took (plus the 100-step resolution of the progress line).
  const auto bytes = io::read_checkpoint_file((dir / "out" / "checkpoint.bin").string());
  const io::CheckpointSummary held = io::checkpoint_summary(bytes);
  ASSERT_FALSE(ck_steps.empty());
  EXPECT_EQ(held.step, ck_steps.back());
  EXPECT_GE(killed_at, held.step);
  long long widest = 0;
  for (std::size_t k = 2; k < ck_steps.size(); ++k) widest = std::max(widest, ck_steps[k] - ck_steps[k - 1]);
  std::printf("[measured] killed at step >= %lld, checkpoint held step %lld (lost %lld steps; intervals of %.1f s "
              "took up to %lld steps), %zu bytes\n",
              killed_at, held.step, killed_at - held.step, every, widest, bytes.size());
  EXPECT_LE(killed_at - held.step, widest + 200) << "more lost than an interval's steps";
  for (const auto& e : fs::directory_iterator(dir / "out"))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << "a torn temporary: " << e.path();

  // Resume: the same curve and result as the uninterrupted run.
  const int err = ::open((dir / "resume-stderr.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const pid_t again = spawn({"sim", (dir / "spec.json").string(), "--out", (dir / "out").string(), "--resume"},
                            dir / "resume-stdout.txt", err);
  ::close(err);
  ::waitpid(again, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << slurp(dir / "resume-stderr.txt");
  EXPECT_NE(slurp(dir / "resume-stderr.txt").find("resuming from"), std::string::npos);
  EXPECT_EQ(slurp(dir / "out" / "curve.csv"), ref.curve_csv);
  const json got = json::parse(slurp(dir / "out" / "result.json"));
  EXPECT_EQ(without_timings(got).dump(), without_timings(ref.result).dump());
  EXPECT_FALSE(fs::exists(dir / "out" / "checkpoint.bin")) << "removed once the result is written";

  // No checkpoint left: --resume says so, naming the file.
  const int err2 = ::open((dir / "missing-stderr.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const pid_t missing = spawn({"sim", (dir / "spec.json").string(), "--out", (dir / "out").string(), "--resume"},
                              dir / "missing-stdout.txt", err2);
  ::close(err2);
  ::waitpid(missing, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1);
  const std::string msg = slurp(dir / "missing-stderr.txt");
  EXPECT_NE(msg.find((dir / "out" / "checkpoint.bin").string()), std::string::npos) << msg;
  fs::remove_all(dir);
}
