#include "client.hpp"
#include "powdem/proto/envelope.hpp"

namespace powdem::client {

using nlohmann::json;

Connection::Connection(const ConnectionOptions& options) : options_(options) {
  if (options_.key_file.empty() != options_.server_key_file.empty())
    throw ClientError(kUsage, "CURVE needs both --key and --server-key");
  if (options_.key_file.empty() && !proto::is_loopback_endpoint(options_.server))
    throw ClientError(kUsage, options_.server + " is not a loopback address: give --key and --server-key (CURVE)");
  reconnect();
}

void Connection::reconnect() {
  socket_.emplace(context_, zmq::socket_type::dealer);
  socket_->set(zmq::sockopt::linger, 0);
  if (!options_.key_file.empty()) {
    try {
      proto::make_curve_client(*socket_, proto::read_keypair(options_.key_file),
                               proto::read_public_key(options_.server_key_file));
    } catch (const std::runtime_error& e) {
      throw ClientError(kUsage, e.what());
    }
  }
  try {
    proto::connect_endpoint(*socket_, options_.server);
  } catch (const zmq::error_t& e) {
    throw ClientError(kUsage, options_.server + ": " + e.what());
  }
}

json Connection::request(const std::string& op, json args) {
  args["op"] = op;
  proto::send(*socket_, {proto::Command::Request, {}, args});
  std::optional<proto::Envelope> reply;
  try {
    reply = proto::receive(*socket_, options_.timeout_ms);
  } catch (const proto::ProtocolError& e) {
    throw ClientError(kError, "bad answer from " + options_.server + ": " + e.what());
  }
  if (!reply) {
    reconnect();  // drop the unanswered request
    throw ClientError(kUnreachable, "no answer from the coordinator at " + options_.server + " within " +
                                        std::to_string(options_.timeout_ms / 1000.0).substr(0, 4) + " s");
  }
  if (reply->command == proto::Command::Error) {
    const std::string code = reply->body.value("code", std::string());
    const int exit = code == "bad_spec" ? kBadSpec : code == "not_found" ? kNotFound
                   : code == "not_ready" ? kNotReady : code == "bad_request" ? kUsage : kError;
    throw ClientError(exit, reply->body.value("error", std::string("error")));
  }
  return reply->body;
}

}  // namespace powdem::client
