#pragma once
// The wire: one envelope type over multipart ZeroMQ messages. Nothing else touches frames.
//   [protocol tag "POWDEM1"] [command: 1 byte] [job id: decimal text, "" if none] [JSON body]
//   [bytes: only CHECKPOINT (always) and WORK (when it carries a checkpoint to resume from)]
// A ROUTER sees one more frame in front: the peer's routing id. Clients and workers both
// talk to the coordinator through DEALER sockets (Majordomo style: one socket, one loop).
// Receiving: whatever a peer sends (random bytes, ill-formed UTF-8, 1e99999, any number of
// frames), decode/receive throw only ProtocolError, whose text is valid UTF-8, and
// receive_routed throws nothing for a bad message. Sending: every frame is ready before the
// first goes out, so a message is sent whole or not at all.
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>
#include <nlohmann/json.hpp>
#include <zmq.hpp>

namespace powdem::proto {

inline constexpr std::string_view kProtocol = "POWDEM1";
// JSON bodies nested deeper than this are refused (the specs and results are a few levels
// deep; the limit keeps recursive consumers such as dump() and schema validation safe).
inline constexpr int kMaxBodyDepth = 64;

enum class Command : std::uint8_t {
  // worker -> coordinator
  Ready = 0x01,       // idle, give me a replica (body: name, threads, host)
  Heartbeat = 0x02,   // both ways (body from a worker: replica or null)
  Progress = 0x03,    // body: replica, strain, strain_max, steps
  Result = 0x04,      // body: replica, result, curve_csv
  Failed = 0x05,      // body: replica, error, kind ("spec"|"run"|"cancelled")
  Disconnect = 0x06,  // both ways: the peer is going away
  Checkpoint = 0x07,  // body: replica, attempt, summary (test, spec_hash, step, ...); bytes frame
  // coordinator -> worker
  Work = 0x10,        // body: replica, index, seed, attempt, spec[, checkpoint]; [bytes frame]
  Cancel = 0x11,      // body: replica; stop computing it
  // client <-> coordinator
  Request = 0x20,     // body: op and its arguments
  Reply = 0x21,       // body: the answer
  Error = 0x22,       // body: error (message), code
};

std::string_view command_name(Command command);

struct Envelope {
  Envelope() = default;
  Envelope(Command c, std::string j = {}, nlohmann::json b = nlohmann::json::object(), std::string bytes = {})
      : command(c), job(std::move(j)), body(std::move(b)), payload(std::move(bytes)) {}
  Command command = Command::Heartbeat;
  std::string job;  // job id in decimal, "" when the message is not about one job
  nlohmann::json body = nlohmann::json::object();
  // The fifth frame, raw bytes (a replica checkpoint, docs/FORMATS.md "Checkpoints"): always
  // there for CHECKPOINT, there for WORK when it carries one; empty (and absent) otherwise.
  std::string payload;
};

// Whether `command` may carry a bytes frame (takes_payload) and must (needs_payload).
bool takes_payload(Command command);
bool needs_payload(Command command);

struct ProtocolError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// DEALER side.
void send(zmq::socket_t& socket, const Envelope& envelope);
// Without blocking: false (and nothing sent) when the message cannot be queued now, e.g. a
// DEALER whose only peer refused the CURVE handshake (a blocking send would wait for ever).
bool try_send(zmq::socket_t& socket, const Envelope& envelope);
// Receives one message (blocks unless the socket is readable); throws ProtocolError for a
// message that is not a valid envelope (it is consumed either way).
Envelope receive(zmq::socket_t& socket);
// Waits up to timeout_ms for a message; std::nullopt on timeout or when a signal interrupts.
std::optional<Envelope> receive(zmq::socket_t& socket, long timeout_ms);
// The same, but also returns std::nullopt as soon as the file descriptor wake_fd (an
// eventfd another thread writes to) is readable, after draining it.
std::optional<Envelope> receive(zmq::socket_t& socket, long timeout_ms, int wake_fd);

// ROUTER side.
void send_to(zmq::socket_t& router, const std::string& peer, const Envelope& envelope);
struct Routed {
  std::string peer;
  // The ZAP user id the handshake gave this peer (ZapHandler: "ROLE KEY", ROLE one of
  // "client", "worker", "any"); "" without CURVE.
  std::string user_id;
  std::optional<Envelope> envelope;  // empty when the message was not a valid envelope
  std::string error;                 // why it was not
};
Routed receive_routed(zmq::socket_t& router);

// Decodes the envelope frames (without the routing id); throws ProtocolError.
Envelope decode(const std::vector<zmq::message_t>& frames, std::size_t first = 0);

// The body as it goes on the wire: compact JSON; ill-formed UTF-8 in its strings becomes
// U+FFFD instead of an exception.
std::string encode_body(const nlohmann::json& body);
// text with every byte that is not part of well-formed UTF-8 written as \xHH: safe to put
// in a JSON string or a log line.
std::string valid_utf8(std::string_view text);
// Arbitrary bytes (a routing id, a foreign protocol tag) as printable ASCII: bytes outside
// 0x20-0x7e and the backslash as \xHH, cut after max_bytes with the total length noted.
std::string printable(std::string_view bytes, std::size_t max_bytes = 64);

}  // namespace powdem::proto
