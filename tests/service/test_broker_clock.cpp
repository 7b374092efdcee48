// The broker loop in-process with an injected clock: liveness and requeue decided by the
// clock, not by sleeping. Real sockets (loopback) and a real database file.
#include <atomic>
#include <thread>
#include <gtest/gtest.h>
#include "broker.hpp"
#include "harness.hpp"

namespace powdem::test {
namespace {

using proto::Command;

struct InProcessBroker {
  TempDir dir;
  std::string endpoint = free_tcp_endpoint();
  std::atomic<double> now{1000.0};
  std::atomic<bool> stop{false};
  server::Store store{dir.file("powdem.db")};
  zmq::context_t context;
  std::thread loop;
  explicit InProcessBroker(server::BrokerOptions options) {
    options.bind = endpoint;
    loop = std::thread([this, options] {
      server::Broker broker(context, store, options, [this] { return now.load(); });
      while (!stop) broker.turn(0.01);
    });
  }
  ~InProcessBroker() {
    stop = true;
    loop.join();
  }
  std::string db() const { return dir.file("powdem.db"); }
};

TEST(BrokerClock, LivenessAndRequeueFollowTheInjectedClock) {
  server::BrokerOptions options;
  options.heartbeat_s = 10;  // in fake seconds: never reached by real time
  options.liveness = 3;
  options.max_attempts = 2;
  InProcessBroker b(options);
  ASSERT_TRUE(wait_ready(b.endpoint, 5));
  RawClient c(b.endpoint);
  ASSERT_TRUE(c.request({{"op", "submit"}, {"spec", small_spec(1)}}));
  ScriptedWorker w(b.endpoint, "w");
  w.ready();
  auto work = w.expect(Command::Work, 5);
  ASSERT_TRUE(work);
  // It confirms the replica, so that its loss counts (docs/SERVICE.md, Reliability).
  w.send(Command::Heartbeat, work->job, {{"replica", work->body["replica"]}});
  ASSERT_TRUE(eventually([&] { return query_int(b.db(), "SELECT confirmed FROM leases") == 1; }, 5));
  // Real time passes, fake time does not: the lease holds.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(query_text(b.db(), "SELECT state FROM replicas"), "running");
  // 29 fake seconds: still alive (expiry is 3 x 10 s after its last message).
  b.now = b.now + 29;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(query_text(b.db(), "SELECT state FROM replicas"), "running");
  // Past the expiry: requeued, attempt counted, and given to the next worker that asks.
  b.now = b.now + 2;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(query_text(b.db(), "SELECT state FROM replicas"), "queued");
  EXPECT_EQ(query_int(b.db(), "SELECT attempts FROM replicas"), 1);
  ScriptedWorker w2(b.endpoint, "w2");
  w2.ready();
  auto again = w2.expect(Command::Work, 5);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->body["attempt"], 2);
  EXPECT_EQ(again->body["replica"], work->body["replica"]);
  w2.send(Command::Heartbeat, again->job, {{"replica", again->body["replica"]}});
  ASSERT_TRUE(eventually([&] { return query_int(b.db(), "SELECT confirmed FROM leases") == 1; }, 5));
  b.now = b.now + 31;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(query_text(b.db(), "SELECT state FROM replicas"), "failed");
}

}  // namespace
}  // namespace powdem::test
