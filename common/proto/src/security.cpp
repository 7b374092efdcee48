#include "powdem/proto/security.hpp"
#include <filesystem>
#include <fstream>
#include <regex>
#include <stdexcept>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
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

}  // namespace

KeyPair generate_keypair() {
  char pub[41] = {}, sec[41] = {};
  if (zmq_curve_keypair(pub, sec) != 0) throw std::runtime_error("zmq_curve_keypair failed: CURVE not available");
  return {pub, sec};
}

void write_keypair(const std::string& base, const KeyPair& keys) {
  const std::string secret_path = base + ".key", public_path = base + ".pub";
  {
    std::ofstream out(secret_path);
    if (!out) throw std::runtime_error(secret_path + ": cannot write");
    out << "# powdem CURVE key pair: keep this file secret\npublic = " << keys.public_key
        << "\nsecret = " << keys.secret_key << "\n";
  }
  ::chmod(secret_path.c_str(), 0600);
  std::ofstream out(public_path);
  if (!out) throw std::runtime_error(public_path + ": cannot write");
  out << "# powdem CURVE public key\npublic = " << keys.public_key << "\n";
}

KeyPair read_keypair(const std::string& path) { return {key_field(path, "public"), key_field(path, "secret")}; }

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
  if (endpoint.rfind("ipc://", 0) == 0 || endpoint.rfind("inproc://", 0) == 0) return true;
  static const std::regex loopback(R"(^tcp://(127\.\d+\.\d+\.\d+|localhost|\[::1\]|::1):\d+$)");
  return std::regex_match(endpoint, loopback);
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
    zmq::poll(items, 1, std::chrono::milliseconds(100));
    if (!(items[0].revents & ZMQ_POLLIN)) continue;
    std::vector<zmq::message_t> f;
    if (!zmq::recv_multipart(socket, std::back_inserter(f)) || f.size() < 6) continue;
    // version, request id, domain, address, identity, mechanism, credentials...
    const std::string request_id = f[1].to_string(), address = f[3].to_string(), mechanism = f[5].to_string();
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
    } else {
      ++rejected_;
      spdlog::warn("zap: rejected {} client from {} (key {})", mechanism, address, client_key.empty() ? "-" : client_key);
    }
    std::array<zmq::const_buffer, 6> reply = {zmq::str_buffer("1.0"), zmq::buffer(request_id),
                                              ok ? zmq::str_buffer("200") : zmq::str_buffer("400"),
                                              ok ? zmq::str_buffer("OK") : zmq::str_buffer("key not authorised"),
                                              zmq::buffer(client_key), zmq::str_buffer("")};
    zmq::send_multipart(socket, reply);
  }
}

}  // namespace powdem::proto
