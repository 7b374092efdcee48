#include "powdem/proto/security.hpp"
#include <filesystem>
#include <fstream>
#include <regex>
#include <stdexcept>
#include <spdlog/spdlog.h>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include "powdem/proto/envelope.hpp"
#include <zmq_addon.hpp>

namespace powdem::proto {
namespace {

std::string trim(std::string s) {
  const auto a = s.find_first_not_of(" \t\r\n\"");
  const auto b = s.find_last_not_of(" \t\r\n\"");
  return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

// key = value lines of a key file; a bare 40-character line counts as "public".
std::string key_field(const std::string& path, const std::string& field) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open key file");
  std::string line;
  while (std::getline(in, line)) {
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos) {
      if (field == "public" && line.size() == 40) return line;
      continue;
    }
    if (trim(line.substr(0, eq)) == field) {
      std::string key = trim(line.substr(eq + 1));
      if (key.size() != 40) throw std::runtime_error(path + ": " + field + " key must be 40 Z85 characters");
      return key;
    }
  }
  throw std::runtime_error(path + ": no " + field + " key");
}

void write_all(int fd, const std::string& path, const std::string& text) {
  for (std::size_t done = 0; done < text.size();) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
}

// Creates path with its final mode from the first byte on (O_CREAT|O_EXCL: never an existing
// file, never through a symlink). replace: written beside it first, then renamed over it, so
// an old key pair stays whole until the new one is complete.
void write_new_file(const std::string& path, const std::string& text, mode_t mode, bool replace) {
  const std::string target = replace ? path + ".new-" + std::to_string(::getpid()) : path;
  if (replace) ::unlink(target.c_str());  // a leftover of an interrupted run of this pid
  const int fd = ::open(target.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, mode);
  if (fd < 0) throw std::runtime_error(target + ": cannot create: " + std::strerror(errno));
  try {
    write_all(fd, target, text);
  } catch (...) {
    ::close(fd);
    ::unlink(target.c_str());
    throw;
  }
  ::close(fd);
  if (replace && ::rename(target.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(target.c_str());
    throw std::runtime_error(path + ": cannot replace: " + std::strerror(err));
  }
}

// tcp://localhost:P -> tcp://127.0.0.1:P (ZeroMQ binds only addresses and interface names;
// connecting would go wherever the resolver says, which need not be loopback).
const std::regex& localhost_endpoint() {
  static const std::regex re(R"(^tcp://localhost:(\d+|\*)$)");
  return re;
}

bool is_ipv6_literal(const std::string& endpoint) {
  return endpoint.rfind("tcp://[", 0) == 0 || endpoint.rfind("tcp://::", 0) == 0;
}

}  // namespace

KeyPair generate_keypair() {
  char pub[41] = {}, sec[41] = {};
  if (zmq_curve_keypair(pub, sec) != 0) throw std::runtime_error("zmq_curve_keypair failed: CURVE not available");
  return {pub, sec};
}

void write_keypair(const std::string& base, const KeyPair& keys, bool force) {
  const std::string secret_path = base + ".key", public_path = base + ".pub";
  if (!force)
    for (const auto& path : {secret_path, public_path})
      if (std::filesystem::exists(std::filesystem::symlink_status(path)))
        throw std::runtime_error(path + ": exists; refusing to overwrite a key pair (keygen --force replaces it)");
  write_new_file(secret_path,
                 "# powdem CURVE key pair: keep this file secret\npublic = " + keys.public_key +
                     "\nsecret = " + keys.secret_key + "\n",
                 0600, force);
  try {
    write_new_file(public_path, "# powdem CURVE public key\npublic = " + keys.public_key + "\n", 0644, force);
  } catch (...) {
    if (!force) ::unlink(secret_path.c_str());  // all or nothing: no secret without its .pub
    throw;
  }
}

KeyPair read_keypair(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && (st.st_mode & 077) != 0)
    spdlog::warn("{}: secret key file is readable by others (mode {:o}): chmod 600 it", path, st.st_mode & 0777);
  return {key_field(path, "public"), key_field(path, "secret")};
}

std::string read_public_key(const std::string& path) { return key_field(path, "public"); }

std::set<std::string> read_authorized_keys(const std::string& path) {
  std::set<std::string> keys;
  namespace fs = std::filesystem;
  if (fs::is_directory(path)) {
    for (const auto& entry : fs::directory_iterator(path))
      if (entry.path().extension() == ".pub") keys.insert(read_public_key(entry.path().string()));
    return keys;
  }
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open authorised keys");
  std::string line;
  while (std::getline(in, line)) {
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    if (const auto eq = line.find('='); eq != std::string::npos) line = trim(line.substr(eq + 1));
    if (line.size() != 40) throw std::runtime_error(path + ": not a 40-character Z85 key: " + line);
    keys.insert(line);
  }
  return keys;
}

bool is_loopback_endpoint(const std::string& endpoint) {
  // Abstract ipc (ipc://@name) has no file and so no permissions: any process of any user in
  // the network namespace can connect. It needs keys like a network address.
  if (endpoint.rfind("ipc://@", 0) == 0) return false;
  if (endpoint.rfind("ipc://", 0) == 0 || endpoint.rfind("inproc://", 0) == 0) return true;
  static const std::regex loopback(R"(^tcp://(127\.\d{1,3}\.\d{1,3}\.\d{1,3}|localhost|\[::1\]|::1):(\d+|\*)$)");
  return std::regex_match(endpoint, loopback);
}

std::string resolve_endpoint(const std::string& endpoint) {
  std::smatch m;
  if (std::regex_match(endpoint, m, localhost_endpoint())) return "tcp://127.0.0.1:" + m[1].str();
  return endpoint;
}

void bind_endpoint(zmq::socket_t& socket, const std::string& endpoint) {
  if (is_ipv6_literal(endpoint)) socket.set(zmq::sockopt::ipv6, 1);
  socket.bind(resolve_endpoint(endpoint));
}

void connect_endpoint(zmq::socket_t& socket, const std::string& endpoint) {
  if (is_ipv6_literal(endpoint)) socket.set(zmq::sockopt::ipv6, 1);
  socket.connect(resolve_endpoint(endpoint));
}

void make_curve_server(zmq::socket_t& socket, const KeyPair& server) {
  socket.set(zmq::sockopt::zap_domain, "powdem");
  socket.set(zmq::sockopt::curve_server, 1);
  socket.set(zmq::sockopt::curve_secretkey, server.secret_key);
}

void make_curve_client(zmq::socket_t& socket, const KeyPair& own, const std::string& server_public) {
  socket.set(zmq::sockopt::curve_serverkey, server_public);
  socket.set(zmq::sockopt::curve_publickey, own.public_key);
  socket.set(zmq::sockopt::curve_secretkey, own.secret_key);
}

ZapHandler::ZapHandler(zmq::context_t& context, std::set<std::string> authorized)
    : authorized_(std::move(authorized)) {
  // Bind here, before any CURVE socket binds, so that no handshake can miss the handler.
  auto socket = std::make_shared<zmq::socket_t>(context, zmq::socket_type::rep);
  socket->set(zmq::sockopt::linger, 0);
  socket->bind("inproc://zeromq.zap.01");
  thread_ = std::thread([this, socket] { serve(*socket); });
}

ZapHandler::~ZapHandler() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void ZapHandler::serve(zmq::socket_t& socket) {
  while (!stop_) {
    zmq::pollitem_t items[] = {{socket.handle(), 0, ZMQ_POLLIN, 0}};
    std::vector<zmq::message_t> f;
    try {
      zmq::poll(items, 1, std::chrono::milliseconds(100));
      if (!(items[0].revents & ZMQ_POLLIN)) continue;
      if (!zmq::recv_multipart(socket, std::back_inserter(f))) continue;
    } catch (const zmq::error_t& e) {
      if (e.num() == EINTR) continue;  // a signal meant for the main loop landed here
      return;                          // ETERM: the context is going away
    }
    // version, request id, domain, address, routing id, mechanism, credentials... (RFC 27)
    const auto frame = [&](std::size_t i) { return i < f.size() ? f[i].to_string() : std::string(); };
    const std::string request_id = frame(1), address = frame(3), mechanism = frame(5);
    bool ok = false;
    std::string client_key;
    if (mechanism == "CURVE" && f.size() >= 7 && f[6].size() == 32) {
      char z85[41] = {};
      zmq_z85_encode(z85, f[6].data<std::uint8_t>(), 32);
      client_key = z85;
      ok = authorized_.count(client_key) > 0;
    }
    if (ok) {
      ++accepted_;
      spdlog::debug("zap: admitted {} from {}", client_key, printable(address));
    } else {
      ++rejected_;
      if (client_key.empty())
        spdlog::warn("zap: rejected a {} peer from {}: CURVE needed", printable(mechanism, 16), printable(address));
      else
        spdlog::warn("zap: rejected CURVE key {} from {}: not authorised", client_key, printable(address));
    }
    std::array<zmq::const_buffer, 6> reply = {zmq::str_buffer("1.0"), zmq::buffer(request_id),
                                              ok ? zmq::str_buffer("200") : zmq::str_buffer("400"),
                                              ok ? zmq::str_buffer("OK") : zmq::str_buffer("key not authorised"),
                                              zmq::buffer(client_key), zmq::str_buffer("")};
    try {
      zmq::send_multipart(socket, reply);
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) return;
    }
  }
}

}  // namespace powdem::proto
