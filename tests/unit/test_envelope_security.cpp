// CURVE key files, endpoint classification and binding, and the ZAP handler
// (common/proto/src/security.cpp).
#include <gtest/gtest.h>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>
#include "powdem/proto/envelope.hpp"
#include "powdem/proto/security.hpp"

namespace {

namespace fs = std::filesystem;
namespace proto = powdem::proto;

struct TempDir {
  fs::path path;
  TempDir() {
    char tmpl[] = "/tmp/powdem-envelope-XXXXXX";
    path = ::mkdtemp(tmpl);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

unsigned mode_of(const std::string& path) {
  struct stat st {};
  EXPECT_EQ(::stat(path.c_str(), &st), 0) << path;
  return st.st_mode & 0777;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), {}};
}

// Sets the umask for one scope: 0 shows that the mode comes from open(), not from it.
struct Umask {
  mode_t old;
  explicit Umask(mode_t m) : old(::umask(m)) {}
  ~Umask() { ::umask(old); }
};

// Captures what spdlog's default logger writes, for one scope.
struct LogCapture {
  std::ostringstream out;
  std::shared_ptr<spdlog::logger> previous = spdlog::default_logger();
  LogCapture() {
    auto logger = std::make_shared<spdlog::logger>("capture", std::make_shared<spdlog::sinks::ostream_sink_mt>(out));
    logger->set_level(spdlog::level::trace);
    spdlog::set_default_logger(logger);
  }
  ~LogCapture() { spdlog::set_default_logger(previous); }
  std::string text() {
    spdlog::default_logger()->flush();
    return out.str();
  }
};

TEST(KeyFiles, SecretIsCreated0600AndPublic0644WhateverTheUmask) {
  TempDir dir;
  Umask none(0);
  const auto keys = proto::generate_keypair();
  proto::write_keypair(dir.file("server"), keys);
  EXPECT_EQ(mode_of(dir.file("server.key")), 0600u);
  EXPECT_EQ(mode_of(dir.file("server.pub")), 0644u);
  const auto read = proto::read_keypair(dir.file("server.key"));
  EXPECT_EQ(read.public_key, keys.public_key);
  EXPECT_EQ(read.secret_key, keys.secret_key);
  EXPECT_EQ(proto::read_public_key(dir.file("server.pub")), keys.public_key);
  EXPECT_EQ(slurp(dir.file("server.pub")).find(keys.secret_key), std::string::npos);
  EXPECT_EQ(proto::read_authorized_keys(dir.path.string()), std::set<std::string>{keys.public_key});
}

TEST(KeyFiles, AnExistingPairIsRefusedUnlessForced) {
  TempDir dir;
  const auto first = proto::generate_keypair(), second = proto::generate_keypair();
  proto::write_keypair(dir.file("w"), first);
  const std::string before = slurp(dir.file("w.key"));
  try {
    proto::write_keypair(dir.file("w"), second);
    ADD_FAILURE() << "overwrote an existing key pair";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("exists"), std::string::npos) << e.what();
  }
  EXPECT_EQ(slurp(dir.file("w.key")), before);
  // Forced: replaced, and a secret file someone had opened up to 0644 comes back 0600.
  ::chmod(dir.file("w.key").c_str(), 0644);
  proto::write_keypair(dir.file("w"), second, /*force=*/true);
  EXPECT_EQ(proto::read_keypair(dir.file("w.key")).secret_key, second.secret_key);
  EXPECT_EQ(proto::read_public_key(dir.file("w.pub")), second.public_key);
  EXPECT_EQ(mode_of(dir.file("w.key")), 0600u);
  for (const auto& entry : fs::directory_iterator(dir.path))  // no temporary left behind
    EXPECT_TRUE(entry.path().extension() == ".key" || entry.path().extension() == ".pub") << entry.path();
}

TEST(KeyFiles, ALonePublicFileOrASymlinkIsRefusedToo) {
  TempDir dir;
  std::ofstream(dir.file("a.pub")) << "public = x\n";
  EXPECT_THROW(proto::write_keypair(dir.file("a"), proto::generate_keypair()), std::runtime_error);
  EXPECT_FALSE(fs::exists(dir.file("a.key")));  // nothing half-written
  fs::create_symlink(dir.file("elsewhere"), dir.file("b.key"));  // dangling: still refused
  EXPECT_THROW(proto::write_keypair(dir.file("b"), proto::generate_keypair()), std::runtime_error);
  EXPECT_FALSE(fs::exists(dir.file("elsewhere")));
}

TEST(KeyFiles, ASecretReadableByOthersIsWarnedAbout) {
  TempDir dir;
  proto::write_keypair(dir.file("k"), proto::generate_keypair());
  ::chmod(dir.file("k.key").c_str(), 0644);
  LogCapture log;
  proto::read_keypair(dir.file("k.key"));
  EXPECT_NE(log.text().find("readable by others"), std::string::npos) << log.text();
}

TEST(Endpoints, WhatIsPrivate) {
  for (const char* e : {"tcp://127.0.0.1:5555", "tcp://127.1.2.3:1", "tcp://localhost:5555", "tcp://[::1]:5555",
                        "tcp://::1:5555", "tcp://127.0.0.1:*", "ipc:///tmp/powdem.sock", "ipc://relative.sock",
                        "inproc://x"})
    EXPECT_TRUE(proto::is_loopback_endpoint(e)) << e;
  // Abstract ipc has no file permissions: any local user can connect, so it needs keys.
  for (const char* e : {"ipc://@powdem", "ipc://@", "tcp://0.0.0.0:5555", "tcp://10.1.2.3:5555", "tcp://eth0:5555",
                        "tcp://localhost.example.org:5555", "tcp://127.0.0.1.example.org:1", "tcp://1270.0.0.1:5",
                        "tcp://127.0.0.1:5555;10.0.0.1:5555", "tcp://10.0.0.1:5;127.0.0.1:5", "tcp://[::]:5555",
                        "tcp://*:5555", "udp://127.0.0.1:5555", "tcp://127.0.0.1", ""})
    EXPECT_FALSE(proto::is_loopback_endpoint(e)) << e;
}

TEST(Endpoints, LocalhostIsBoundAs127001) {
  EXPECT_EQ(proto::resolve_endpoint("tcp://localhost:5555"), "tcp://127.0.0.1:5555");
  EXPECT_EQ(proto::resolve_endpoint("tcp://localhost:*"), "tcp://127.0.0.1:*");
  EXPECT_EQ(proto::resolve_endpoint("tcp://localhost.example.org:5"), "tcp://localhost.example.org:5");
  EXPECT_EQ(proto::resolve_endpoint("ipc:///tmp/x"), "ipc:///tmp/x");
  zmq::context_t context;
  zmq::socket_t router(context, zmq::socket_type::router), dealer(context, zmq::socket_type::dealer);
  for (auto* s : {&router, &dealer}) s->set(zmq::sockopt::linger, 0);
  proto::bind_endpoint(router, "tcp://localhost:*");  // plain bind: "No such device"
  const std::string bound = router.get(zmq::sockopt::last_endpoint);
  ASSERT_EQ(bound.rfind("tcp://127.0.0.1:", 0), 0u) << bound;
  proto::connect_endpoint(dealer, "tcp://localhost:" + bound.substr(bound.rfind(':') + 1));
  proto::send(dealer, {proto::Command::Heartbeat, "", {{"hello", 1}}});
  zmq::pollitem_t items[] = {{router.handle(), 0, ZMQ_POLLIN, 0}};
  zmq::poll(items, 1, std::chrono::milliseconds(5000));
  ASSERT_TRUE(items[0].revents & ZMQ_POLLIN);
  const auto routed = proto::receive_routed(router);
  ASSERT_TRUE(routed.envelope) << routed.error;
  EXPECT_EQ(routed.envelope->body["hello"], 1);
}

TEST(Endpoints, Ipv6LoopbackBindsWithIpv6TurnedOn) {
  zmq::context_t context;
  zmq::socket_t router(context, zmq::socket_type::router);
  router.set(zmq::sockopt::linger, 0);
  try {
    proto::bind_endpoint(router, "tcp://[::1]:*");
  } catch (const zmq::error_t& e) {
    GTEST_SKIP() << "no IPv6 loopback on this host: " << e.what();
  }
  EXPECT_EQ(router.get(zmq::sockopt::last_endpoint).rfind("tcp://[::1]:", 0), 0u);
}

// A CURVE server guarded by the ZAP handler: an authorised key gets through; any other is
// refused, counted, and logged at warn with its Z85 key and address.
TEST(Zap, RefusedKeysAreLoggedWithTheirAddress) {
  zmq::context_t context;
  const auto server_keys = proto::generate_keypair(), good = proto::generate_keypair(),
             bad = proto::generate_keypair();
  LogCapture log;
  proto::ZapHandler zap(context, {good.public_key});
  zmq::socket_t router(context, zmq::socket_type::router);
  router.set(zmq::sockopt::linger, 0);
  proto::make_curve_server(router, server_keys);
  router.bind("tcp://127.0.0.1:*");
  const std::string endpoint = router.get(zmq::sockopt::last_endpoint);
  const auto try_client = [&](const proto::KeyPair& keys) {
    zmq::socket_t dealer(context, zmq::socket_type::dealer);
    dealer.set(zmq::sockopt::linger, 0);
    proto::make_curve_client(dealer, keys, server_keys.public_key);
    dealer.connect(endpoint);
    proto::send(dealer, {proto::Command::Heartbeat, "", {{"from", keys.public_key}}});
    zmq::pollitem_t items[] = {{router.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 1, std::chrono::milliseconds(1500));
    if (!(items[0].revents & ZMQ_POLLIN)) return false;
    const auto routed = proto::receive_routed(router);
    return routed.envelope && routed.envelope->body["from"] == keys.public_key;
  };
  EXPECT_TRUE(try_client(good));
  EXPECT_FALSE(try_client(bad));
  EXPECT_GE(zap.accepted(), 1);
  EXPECT_GE(zap.rejected(), 1);
  const std::string text = log.text();
  EXPECT_NE(text.find("[warning] zap: rejected CURVE key " + bad.public_key + " from 127.0.0.1"), std::string::npos)
      << text;
  EXPECT_EQ(text.find("rejected CURVE key " + good.public_key), std::string::npos) << text;
}

}  // namespace
