#include "powdem/proto/envelope.hpp"
#include <zmq_addon.hpp>

namespace powdem::proto {
namespace {

bool known(std::uint8_t c) {
  switch (static_cast<Command>(c)) {
    case Command::Ready: case Command::Heartbeat: case Command::Progress: case Command::Result:
    case Command::Failed: case Command::Disconnect: case Command::Work: case Command::Cancel:
    case Command::Request: case Command::Reply: case Command::Error:
      return true;
  }
  return false;
}

void send_frames(zmq::socket_t& socket, const Envelope& e) {
  const std::uint8_t command = static_cast<std::uint8_t>(e.command);
  const std::string body = e.body.dump();
  socket.send(zmq::buffer(kProtocol), zmq::send_flags::sndmore);
  socket.send(zmq::buffer(&command, 1), zmq::send_flags::sndmore);
  socket.send(zmq::buffer(e.job), zmq::send_flags::sndmore);
  socket.send(zmq::buffer(body), zmq::send_flags::none);
}

std::vector<zmq::message_t> receive_frames(zmq::socket_t& socket) {
  std::vector<zmq::message_t> frames;
  if (!zmq::recv_multipart(socket, std::back_inserter(frames))) throw ProtocolError("no message");
  return frames;
}

}  // namespace

std::string_view command_name(Command command) {
  switch (command) {
    case Command::Ready: return "READY";
    case Command::Heartbeat: return "HEARTBEAT";
    case Command::Progress: return "PROGRESS";
    case Command::Result: return "RESULT";
    case Command::Failed: return "FAILED";
    case Command::Disconnect: return "DISCONNECT";
    case Command::Work: return "WORK";
    case Command::Cancel: return "CANCEL";
    case Command::Request: return "REQUEST";
    case Command::Reply: return "REPLY";
    case Command::Error: return "ERROR";
  }
  return "UNKNOWN";
}

Envelope decode(const std::vector<zmq::message_t>& frames, std::size_t first) {
  if (frames.size() != first + 4)
    throw ProtocolError("expected 4 frames (tag, command, job, body), got " + std::to_string(frames.size() - first));
  if (frames[first].to_string_view() != kProtocol)
    throw ProtocolError("unknown protocol tag '" + frames[first].to_string() + "' (expected " +
                        std::string(kProtocol) + ")");
  const auto& command = frames[first + 1];
  if (command.size() != 1 || !known(*command.data<std::uint8_t>()))
    throw ProtocolError("unknown command frame");
  Envelope e;
  e.command = static_cast<Command>(*command.data<std::uint8_t>());
  e.job = frames[first + 2].to_string();
  try {
    e.body = nlohmann::json::parse(frames[first + 3].to_string_view());
  } catch (const nlohmann::json::parse_error& err) {
    throw ProtocolError(std::string("malformed JSON body: ") + err.what());
  }
  if (!e.body.is_object()) throw ProtocolError("JSON body must be an object");
  return e;
}

void send(zmq::socket_t& socket, const Envelope& envelope) { send_frames(socket, envelope); }

Envelope receive(zmq::socket_t& socket) { return decode(receive_frames(socket)); }

std::optional<Envelope> receive(zmq::socket_t& socket, long timeout_ms) {
  zmq::pollitem_t items[] = {{socket.handle(), 0, ZMQ_POLLIN, 0}};
  try {
    zmq::poll(items, 1, std::chrono::milliseconds(timeout_ms));
  } catch (const zmq::error_t& e) {
    if (e.num() == EINTR) return std::nullopt;  // a signal: the caller checks its flags
    throw;
  }
  if (!(items[0].revents & ZMQ_POLLIN)) return std::nullopt;
  return receive(socket);
}

void send_to(zmq::socket_t& router, const std::string& peer, const Envelope& envelope) {
  router.send(zmq::buffer(peer), zmq::send_flags::sndmore);
  send_frames(router, envelope);
}

Routed receive_routed(zmq::socket_t& router) {
  Routed out;
  auto frames = receive_frames(router);
  if (frames.empty()) return out;
  out.peer = frames[0].to_string();
  try {
    out.envelope = decode(frames, 1);
  } catch (const ProtocolError& e) {
    out.error = e.what();
  }
  return out;
}

}  // namespace powdem::proto
