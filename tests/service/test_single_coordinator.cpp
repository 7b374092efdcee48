// One coordinator per database (docs/SERVICE.md, Reliability): a second powdemd on the same
// file is refused naming the file and the holder's pid; readers (--db) stay allowed; the lock
// dies with its holder, kill -9 included. Real powdemd processes.
#include <chrono>
#include <csignal>
#include <unistd.h>
#include <filesystem>
#include <gtest/gtest.h>
#include "harness.hpp"

namespace powdem::test {
namespace {

using nlohmann::json;

TEST(SingleCoordinator, SecondCoordinatorOnTheSameDatabaseIsRefused) {
  TempDir dir;
  Coordinator first(dir);
  ASSERT_TRUE(wait_ready(first.endpoint, 10)) << read_file(first.log);
  const Output submitted = run({POWDEM_PATH, "--server", first.endpoint, "--json", "submit",
                                dir.write("spec.json", small_spec(2).dump())});
  ASSERT_EQ(submitted.code, 0) << submitted.err;

  // The same file under another name (a symlink) is the same database.
  std::filesystem::create_symlink(first.db, dir.file("alias.db"));
  for (const std::string& db : {first.db, dir.file("alias.db")}) {
    const Output second = run({POWDEMD_PATH, "--bind", free_tcp_endpoint(), "--db", db});
    EXPECT_EQ(second.code, 2) << second.err;
    const std::string all = second.out + second.err;
    EXPECT_NE(all.find("another coordinator (pid " + std::to_string(first.process.pid()) + ")"), std::string::npos) << all;
    EXPECT_NE(all.find(db), std::string::npos) << all;
    EXPECT_NE(all.find("-coordinator.lock"), std::string::npos) << all;
  }
  // The first one is untouched and still serves; nothing was dispatched twice.
  EXPECT_TRUE(first.process.running());
  EXPECT_TRUE(wait_ready(first.endpoint, 5));
  EXPECT_EQ(query_int(first.db, "SELECT COUNT(*) FROM replicas WHERE state='queued'"), 2);
  // Readers need no lock.
  const Output results = run({POWDEM_PATH, "--json", "results", "1", "--db", first.db});
  EXPECT_EQ(results.code, 0) << results.err;

  // The lock goes with its holder, however it ends: a restart after kill -9 is not blocked by
  // the lock file left behind.
  first.kill9();
  ASSERT_TRUE(std::filesystem::exists(first.db + "-coordinator.lock"));
  first.start();
  EXPECT_TRUE(wait_ready(first.endpoint, 10)) << read_file(first.log);
  EXPECT_TRUE(first.process.running());
}

TEST(SingleCoordinator, UnwritableLockIsARefusalNamingTheFile) {
  TempDir dir;
  std::filesystem::create_directory(dir.file("ro"));
  std::filesystem::permissions(dir.file("ro"), std::filesystem::perms::owner_read | std::filesystem::perms::owner_exec);
  if (::geteuid() == 0) GTEST_SKIP() << "root writes anywhere";
  const Output o = run({POWDEMD_PATH, "--bind", free_tcp_endpoint(), "--db", dir.file("ro/powdem.db")});
  EXPECT_EQ(o.code, 1);
  EXPECT_NE((o.out + o.err).find("ro/powdem.db-coordinator.lock"), std::string::npos) << o.err;
  std::filesystem::permissions(dir.file("ro"), std::filesystem::perms::owner_all);
}

// `powdem run` watches its children while it submits (issue 10): a private coordinator that
// cannot start is reported at once, with its reason, not as "no answer" after 22 s.
TEST(SingleCoordinator, PowdemRunReportsACoordinatorThatCouldNotStart) {
  TempDir dir;
  Coordinator holder(dir);
  ASSERT_TRUE(wait_ready(holder.endpoint, 10));
  const auto t0 = std::chrono::steady_clock::now();
  const Output o = run({POWDEM_PATH, "run", dir.write("spec.json", small_spec(1).dump()), "--workers", "1", "--db", holder.db},
                       {{"POWDEM_CACHE", POWDEM_TEST_CACHE}}, dir.path());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(o.code, 1) << o.err;
  EXPECT_NE(o.err.find("powdemd exited before the job was submitted"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("another coordinator (pid " + std::to_string(holder.process.pid()) + ")"), std::string::npos) << o.err;
  EXPECT_LT(seconds, 15.0);
  EXPECT_EQ(query_int(holder.db, "SELECT COUNT(*) FROM jobs"), 0);
}

}  // namespace
}  // namespace powdem::test
