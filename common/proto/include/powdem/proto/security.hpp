#pragma once
// CURVE security: key pairs, key files, and a ZAP handler that admits only authorised
// client keys. Loopback and ipc endpoints may run without keys; any other address needs
// them (powdemd refuses to start otherwise).
#include <atomic>
#include <set>
#include <string>
#include <thread>
#include <zmq.hpp>

namespace powdem::proto {

struct KeyPair {
  std::string public_key;  // Z85, 40 characters
  std::string secret_key;  // Z85, 40 characters
};

KeyPair generate_keypair();
// Writes BASE.key (public and secret, mode 0600) and BASE.pub (public only).
void write_keypair(const std::string& base, const KeyPair& keys);
// Reads a .key file written by write_keypair; throws std::runtime_error naming the file.
KeyPair read_keypair(const std::string& path);
// Reads the public key from a .pub or .key file.
std::string read_public_key(const std::string& path);
// Authorised client keys: a file with one public key per line ("public = KEY" or KEY,
// '#' comments), or a folder whose *.pub files are read.
std::set<std::string> read_authorized_keys(const std::string& path);

// tcp://127.x.x.x, tcp://localhost, tcp://[::1], ipc:// and inproc:// are private.
bool is_loopback_endpoint(const std::string& endpoint);

void make_curve_server(zmq::socket_t& socket, const KeyPair& server);
void make_curve_client(zmq::socket_t& socket, const KeyPair& own, const std::string& server_public);

// ZeroMQ Authentication Protocol handler (RFC 27) on its own thread, in the context of the
// sockets it guards. Create it before binding the CURVE server socket.
class ZapHandler {
 public:
  ZapHandler(zmq::context_t& context, std::set<std::string> authorized);
  ~ZapHandler();
  ZapHandler(const ZapHandler&) = delete;
  ZapHandler& operator=(const ZapHandler&) = delete;
  long accepted() const { return accepted_; }
  long rejected() const { return rejected_; }

 private:
  void serve(zmq::socket_t& socket);
  std::set<std::string> authorized_;
  std::atomic<bool> stop_{false};
  std::atomic<long> accepted_{0}, rejected_{0};
  std::thread thread_;
};

}  // namespace powdem::proto
