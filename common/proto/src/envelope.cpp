#include "powdem/proto/envelope.hpp"
#include "powdem/io/json_text.hpp"
#include <array>
#include <charconv>
#include <cstdint>
#include <limits>
#include <unistd.h>
#include <zmq_addon.hpp>

namespace powdem::proto {
namespace {

bool known(std::uint8_t c) {
  switch (static_cast<Command>(c)) {
    case Command::Ready: case Command::Heartbeat: case Command::Progress: case Command::Result:
    case Command::Failed: case Command::Disconnect: case Command::Checkpoint: case Command::Work: case Command::Cancel:
    case Command::Request: case Command::Reply: case Command::Error:
      return true;
  }
  return false;
}

// Length of the well-formed UTF-8 sequence at s[i] (RFC 3629: no overlongs, no surrogates,
// nothing above U+10FFFF), 0 when there is none.
std::size_t utf8_sequence(std::string_view s, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = byte(i);
  if (c < 0x80) return 1;
  std::size_t n;
  unsigned char lo = 0x80, hi = 0xBF;  // allowed range of the second byte
  if (c >= 0xC2 && c <= 0xDF) n = 2;
  else if (c == 0xE0) n = 3, lo = 0xA0;
  else if (c == 0xED) n = 3, hi = 0x9F;
  else if (c >= 0xE1 && c <= 0xEF) n = 3;
  else if (c == 0xF0) n = 4, lo = 0x90;
  else if (c >= 0xF1 && c <= 0xF3) n = 4;
  else if (c == 0xF4) n = 4, hi = 0x8F;
  else return 0;
  if (i + n > s.size()) return 0;
  if (byte(i + 1) < lo || byte(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if (byte(i + k) < 0x80 || byte(i + k) > 0xBF) return 0;
  return n;
}

void append_hex(std::string& out, unsigned char c) {
  static constexpr char digits[] = "0123456789abcdef";
  out += "\\x";
  out += digits[c >> 4];
  out += digits[c & 0xF];
}

// Frames of a message in the order they go out, ready before the first byte is sent.
// nonblocking: the first frame with ZMQ_DONTWAIT; false when it could not be queued (a
// DEALER without a connected peer), and then nothing was sent. Once the first frame is
// queued, ZeroMQ takes the rest of the message whole.
bool send_prepared(zmq::socket_t& socket, const std::string* peer, const Envelope& e, bool nonblocking = false) {
  const std::string body = encode_body(e.body);  // may allocate or fail: before any send
  const std::uint8_t command = static_cast<std::uint8_t>(e.command);
  const bool payload = !e.payload.empty() || needs_payload(e.command);
  if (payload && !takes_payload(e.command))
    throw ProtocolError(std::string(command_name(e.command)) + " carries no bytes frame");
  std::array<zmq::const_buffer, 6> frames;
  std::size_t n = 0;
  if (peer) frames[n++] = zmq::buffer(*peer);
  frames[n++] = zmq::buffer(kProtocol);
  frames[n++] = zmq::buffer(&command, 1);
  frames[n++] = zmq::buffer(e.job);
  frames[n++] = zmq::buffer(body);
  if (payload) frames[n++] = zmq::buffer(e.payload);
  for (std::size_t i = 0; i < n; ++i) {
    zmq::send_flags flags = i + 1 < n ? zmq::send_flags::sndmore : zmq::send_flags::none;
    if (i == 0 && nonblocking) flags = flags | zmq::send_flags::dontwait;
    if (!socket.send(frames[i], flags) && i == 0) return false;
  }
  return true;
}

std::vector<zmq::message_t> receive_frames(zmq::socket_t& socket) {
  std::vector<zmq::message_t> frames;
  if (!zmq::recv_multipart(socket, std::back_inserter(frames))) throw ProtocolError("no message");
  return frames;
}

void check_job(std::string_view job) {
  if (job.empty()) return;
  long long value = 0;
  const auto [end, ec] = std::from_chars(job.data(), job.data() + job.size(), value);
  if (ec != std::errc() || end != job.data() + job.size() || value < 0 || job.front() == '-' || job.front() == '+')
    throw ProtocolError("job frame must be a decimal id or empty, got '" + printable(job, 32) + "'");
}

nlohmann::json parse_body(std::string_view text) {
  // Strict (io/json_text.hpp): a duplicate key is refused, not "last one wins", nothing may
  // follow the body, numbers keep their written type (results store 1500000.0 as written),
  // strings may hold U+0000 (the coordinator refuses them in specs, naming the field).
  io::StrictJsonOptions options;
  options.integral_numbers_as_integers = false;
  options.refuse_nul_strings = false;
  options.max_depth = kMaxBodyDepth;
  try {
    return io::parse_strict_json(text, options);
  } catch (const nlohmann::json::exception& err) {
    // parse_error (syntax, ill-formed UTF-8) and out_of_range (1e99999, 5000 digits): the
    // text quotes the offending bytes, so it is made valid UTF-8 before it goes anywhere.
    throw ProtocolError("malformed JSON body: " + valid_utf8(err.what()));
  }
}

}  // namespace

std::string valid_utf8(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    if (const std::size_t n = utf8_sequence(text, i); n > 0) {
      out.append(text.substr(i, n));
      i += n;
    } else {
      append_hex(out, static_cast<unsigned char>(text[i++]));
    }
  }
  return out;
}

std::string printable(std::string_view bytes, std::size_t max_bytes) {
  std::string out;
  const std::size_t n = std::min(bytes.size(), max_bytes);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(bytes[i]);
    if (c >= 0x20 && c < 0x7F && c != '\\') out += static_cast<char>(c);
    else append_hex(out, c);
  }
  if (bytes.size() > n) out += "...(" + std::to_string(bytes.size()) + " bytes)";
  return out;
}

std::string encode_body(const nlohmann::json& body) {
  // Strings the sender built from raw bytes (an exception text, a path) may be ill-formed
  // UTF-8: replaced by U+FFFD instead of throwing in the middle of a message.
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string_view command_name(Command command) {
  switch (command) {
    case Command::Ready: return "READY";
    case Command::Heartbeat: return "HEARTBEAT";
    case Command::Progress: return "PROGRESS";
    case Command::Result: return "RESULT";
    case Command::Failed: return "FAILED";
    case Command::Disconnect: return "DISCONNECT";
    case Command::Checkpoint: return "CHECKPOINT";
    case Command::Work: return "WORK";
    case Command::Cancel: return "CANCEL";
    case Command::Request: return "REQUEST";
    case Command::Reply: return "REPLY";
    case Command::Error: return "ERROR";
  }
  return "UNKNOWN";
}

bool takes_payload(Command command) { return command == Command::Checkpoint || command == Command::Work; }
bool needs_payload(Command command) { return command == Command::Checkpoint; }

Envelope decode(const std::vector<zmq::message_t>& frames, std::size_t first) {
  const std::size_t count = frames.size() > first ? frames.size() - first : 0;
  // Four frames; a fifth (bytes) only for the commands that carry one (checked below, once
  // the command is known).
  if (count != 4 && count != 5)
    throw ProtocolError("expected 4 frames (tag, command, job, body), got " + std::to_string(count));
  if (frames[first].to_string_view() != kProtocol)
    throw ProtocolError("unknown protocol tag '" + printable(frames[first].to_string_view(), 32) + "' (expected " +
                        std::string(kProtocol) + ")");
  const auto& command = frames[first + 1];
  if (command.size() != 1)
    throw ProtocolError("unknown command frame: " + std::to_string(command.size()) + " bytes (expected 1)");
  const std::uint8_t byte = *command.data<std::uint8_t>();
  if (!known(byte)) throw ProtocolError("unknown command frame: " + printable({command.data<char>(), 1}, 1));
  Envelope e;
  e.command = static_cast<Command>(byte);
  if (count == 5 && !takes_payload(e.command))
    throw ProtocolError("expected 4 frames (tag, command, job, body) for " + std::string(command_name(e.command)) +
                        ", got 5");
  if (count == 4 && needs_payload(e.command))
    throw ProtocolError(std::string(command_name(e.command)) + " without its bytes frame (5 frames expected, got 4)");
  check_job(frames[first + 2].to_string_view());
  e.job = frames[first + 2].to_string();
  e.body = parse_body(frames[first + 3].to_string_view());
  if (!e.body.is_object()) throw ProtocolError("JSON body must be an object");
  if (count == 5) e.payload = frames[first + 4].to_string();
  return e;
}

void send(zmq::socket_t& socket, const Envelope& envelope) { send_prepared(socket, nullptr, envelope); }
bool try_send(zmq::socket_t& socket, const Envelope& envelope) { return send_prepared(socket, nullptr, envelope, true); }

Envelope receive(zmq::socket_t& socket) { return decode(receive_frames(socket)); }

std::optional<Envelope> receive(zmq::socket_t& socket, long timeout_ms) { return receive(socket, timeout_ms, -1); }

std::optional<Envelope> receive(zmq::socket_t& socket, long timeout_ms, int wake_fd) {
  zmq::pollitem_t items[] = {{socket.handle(), 0, ZMQ_POLLIN, 0}, {nullptr, wake_fd, ZMQ_POLLIN, 0}};
  try {
    zmq::poll(items, wake_fd >= 0 ? 2 : 1, std::chrono::milliseconds(timeout_ms));
  } catch (const zmq::error_t& e) {
    if (e.num() == EINTR) return std::nullopt;  // a signal: the caller checks its flags
    throw;
  }
  if (items[0].revents & ZMQ_POLLIN) return receive(socket);
  if (wake_fd >= 0 && (items[1].revents & ZMQ_POLLIN)) {
    std::uint64_t count = 0;
    [[maybe_unused]] const ssize_t n = ::read(wake_fd, &count, sizeof count);  // (non-blocking: drains it)
  }
  return std::nullopt;
}

void send_to(zmq::socket_t& router, const std::string& peer, const Envelope& envelope) {
  send_prepared(router, &peer, envelope);
}

Routed receive_routed(zmq::socket_t& router) {
  Routed out;
  const auto frames = receive_frames(router);
  if (frames.empty()) {
    out.error = "empty message";
    return out;
  }
  out.peer = frames[0].to_string();
  // Metadata set by the ZAP handler at the handshake; a peer cannot choose it.
  try {
    // (on a frame the peer sent: the routing id frame is the ROUTER's own)
    if (const char* id = const_cast<zmq::message_t&>(frames.back()).gets("User-Id")) out.user_id = id;
  } catch (const zmq::error_t&) {  // EINVAL: no such property (no ZAP, e.g. loopback without keys)
  }
  try {
    out.envelope = decode(frames, 1);
  } catch (const ProtocolError& e) {
    out.error = e.what();
  }
  return out;
}

}  // namespace powdem::proto
