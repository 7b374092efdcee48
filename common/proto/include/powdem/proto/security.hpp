#pragma once
// CURVE security: key pairs, key files, and a ZAP handler that admits only authorised
// client keys. Loopback, file ipc and inproc endpoints may run without keys; any other
// address, abstract ipc included, needs them (powdemd refuses to start otherwise).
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
// Writes BASE.key (public and secret) and BASE.pub (public only). BASE.key is created with
// mode 0600 (O_CREAT|O_EXCL: never readable by others, not even for a moment), BASE.pub 0644
// (both less the umask). An existing BASE.key or BASE.pub is refused (std::runtime_error)
// unless force, which replaces each file by a rename (the old pair stays whole until then).
void write_keypair(const std::string& base, const KeyPair& keys, bool force = false);
// Reads a .key file written by write_keypair; throws std::runtime_error naming the file.
// Warns (spdlog) when the file is readable by group or others.
KeyPair read_keypair(const std::string& path);
// Reads the public key from a .pub or .key file.
std::string read_public_key(const std::string& path);
// Authorised client keys: a file with one public key per line ("public = KEY" or KEY,
// '#' comments), or a folder whose *.pub files are read.
std::set<std::string> read_authorized_keys(const std::string& path);

// Private endpoints, which may run without keys: tcp://127.x.x.x:P, tcp://localhost:P (taken
// as 127.0.0.1, see resolve_endpoint), tcp://[::1]:P, ipc://PATH (guarded by the socket
// file's permissions) and inproc://. Not private: every other address, and abstract ipc
// (ipc://@NAME), which has no file permissions: any local user can connect to it.
bool is_loopback_endpoint(const std::string& endpoint);
// The endpoint ZeroMQ is given: tcp://localhost:P becomes tcp://127.0.0.1:P (ZeroMQ cannot
// bind a host name, and a connect to "localhost" would go wherever the resolver says); any
// other endpoint is returned as it is.
std::string resolve_endpoint(const std::string& endpoint);
// socket.bind / socket.connect through resolve_endpoint, with IPv6 turned on for an IPv6
// literal (tcp://[::1]:P fails with "No such device" otherwise).
void bind_endpoint(zmq::socket_t& socket, const std::string& endpoint);
void connect_endpoint(zmq::socket_t& socket, const std::string& endpoint);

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
