// The wire under hostile input (common/proto/src/envelope.cpp): seeded random and
// hand-made malformed frame sets through decode and through a real inproc ROUTER/DEALER
// pair. Nothing but ProtocolError may come out, its text must be valid UTF-8 (it is sent
// back to the peer inside a JSON string), and valid envelopes must round-trip.
#include <gtest/gtest.h>
#include <random>
#include <string>
#include <vector>
#include <zmq_addon.hpp>
#include "powdem/proto/envelope.hpp"

namespace {

using powdem::proto::Command;
using powdem::proto::Envelope;
using powdem::proto::ProtocolError;
using json = nlohmann::json;
namespace proto = powdem::proto;

constexpr std::uint64_t kSeed = 20260101;
const std::vector<Command> kCommands = {Command::Ready, Command::Heartbeat, Command::Progress, Command::Result,
                                        Command::Failed, Command::Disconnect, Command::Checkpoint, Command::Work,
                                        Command::Cancel, Command::Request, Command::Reply, Command::Error};

std::string random_bytes(std::mt19937_64& rng, std::size_t max_len) {
  std::string s(std::uniform_int_distribution<std::size_t>(0, max_len)(rng), '\0');
  for (auto& c : s) c = static_cast<char>(rng() & 0xFF);
  return s;
}

// Bodies that broke or could break the parser or what follows it.
std::vector<std::string> hostile_bodies() {
  std::vector<std::string> b = {
      "", " ", "1e99999", "-1e99999", "{\"a\": 1e99999}", "{\"a\": [1, 2, -1e400]}",
      std::string(5000, '7'), "{\"n\": " + std::string(5000, '9') + "}", "{\"n\": -" + std::string(400, '1') + "}",
      "\"\xff\"", "{\"x\": \"\xc3\x28\"}", "{\"\xfe\": 1}", "{\"x\": \"\xc0\xaf\"}",  // ill-formed UTF-8
      "{\"x\": \"\xed\xa0\x80\"}",                                                   // an encoded surrogate
      "{\"x\": \"\\ud800\"}", "{\"x\": \"\\udc00\\ud800\"}", "{\"x\": \"\\u00\"}",     // bad escapes
      std::string("{\"x\": \"a\0b\"}", 12), std::string("\0", 1), "{\"a\":1}\xff", "{\"a\":1} {}",
      "\xef\xbb\xbf{}", "{}", "[]", "null", "true", "42", "\"text\"", "{\"a\":", "{\"a\" 1}", "{,}",
      "{\"a\":nan}", "{\"a\":Infinity}", "{\"a\":0x10}", "{\"a\":01}", "{\"a\":1.}", "{\"a\":.5}",
      std::string(100000, '['), std::string(70, '[') + std::string(70, ']'),
      "{\"a\":" + std::string(64, '[') + std::string(64, ']') + "}",
  };
  std::string deep_object;
  for (int i = 0; i < 200; ++i) deep_object += "{\"a\":";
  b.push_back(deep_object + "1" + std::string(200, '}'));
  return b;
}

std::vector<std::string> hostile_jobs() {
  return {"", "1", "007", "9223372036854775807", "9223372036854775808", "99999999999999999999999", "-1", "+1",
          "1 ", " 1", "0x10", "abc", "\xff", std::string("1\0", 2), std::string(1000, '5')};
}

// One frame set, as a peer could send it (the ROUTER adds the routing id in front).
std::vector<std::string> hostile_frames(std::mt19937_64& rng) {
  static const auto bodies = hostile_bodies();
  static const auto jobs = hostile_jobs();
  const auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  switch (pick(6)) {
    case 0: {  // random frames, random count
      std::vector<std::string> f(pick(9));
      for (auto& s : f) s = random_bytes(rng, 48);
      return f;
    }
    case 1: {  // too many frames
      std::vector<std::string> f(5 + pick(60), std::string("POWDEM1"));
      for (std::size_t i = 1; i < f.size(); ++i) f[i] = random_bytes(rng, 4);
      return f;
    }
    case 2:  // right shape, any command byte (most are not commands), hostile job and body
      return {std::string(proto::kProtocol), std::string(1, static_cast<char>(rng() & 0xFF)), jobs[pick(jobs.size())],
              bodies[pick(bodies.size())]};
    case 3: {  // a valid command with a hostile body or job
      const auto c = static_cast<char>(kCommands[pick(kCommands.size())]);
      return {std::string(proto::kProtocol), std::string(1, c), pick(2) ? jobs[pick(jobs.size())] : "12",
              bodies[pick(bodies.size())]};
    }
    case 4: {  // a valid envelope with a few bytes flipped anywhere
      std::vector<std::string> f = {std::string(proto::kProtocol), std::string(1, static_cast<char>(Command::Request)),
                                    "3", R"({"op":"submit","spec":{"test":"crush","diameter":1e-07,"name":"\u00e9"}})"};
      for (std::size_t k = 0, n = 1 + pick(4); k < n; ++k) {
        auto& frame = f[pick(f.size())];
        if (!frame.empty()) frame[pick(frame.size())] = static_cast<char>(rng() & 0xFF);
      }
      return f;
    }
    default: {  // wrong tags, empty frames, wrong command widths
      const std::vector<std::string> tags = {"", "POWDEM", "POWDEM2", "powdem1", "POWDEM1\xff", "\xff\xfe\xfd",
                                             std::string(200, '\xc3')};
      std::string command = pick(3) == 0 ? std::string() : random_bytes(rng, 3);
      return {pick(2) ? tags[pick(tags.size())] : std::string(proto::kProtocol), command, "", "{}"};
    }
  }
}

std::vector<zmq::message_t> to_messages(const std::vector<std::string>& frames) {
  std::vector<zmq::message_t> m;
  for (const auto& f : frames) m.emplace_back(f.data(), f.size());
  return m;
}

bool is_valid_utf8(const std::string& s) { return proto::valid_utf8(s) == s; }

// The broker answers a bad message with its error text in a JSON string: that must work.
void expect_safe_text(const std::string& what) {
  EXPECT_TRUE(is_valid_utf8(what)) << proto::printable(what, 200);
  const json answer = {{"error", "protocol error: " + what}};
  EXPECT_NO_THROW((void)answer.dump()) << proto::printable(what, 200);
}

// A random JSON value of valid UTF-8 strings and finite numbers.
json random_json(std::mt19937_64& rng, int depth) {
  const auto pick = [&](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
  const auto random_text = [&] {
    static const std::vector<std::string> pieces = {"a", "Z", " ", "\"", "\\", "/", "\n", "\t", std::string("\0", 1),
                                                    "\x7f", "\xc3\xa9", "\xe2\x82\xac", "\xf0\x9f\x98\x80", "\xef\xbf\xbd"};
    std::string s;
    for (int i = 0, n = pick(12); i < n; ++i) s += pieces[static_cast<std::size_t>(pick(static_cast<int>(pieces.size())))];
    return s;
  };
  switch (depth <= 0 ? pick(6) : pick(8)) {
    case 0: return nullptr;
    case 1: return pick(2) == 1;
    case 2: return static_cast<std::int64_t>(rng());
    case 3: return static_cast<std::uint64_t>(rng());
    case 4: return std::uniform_real_distribution<double>(-1e300, 1e300)(rng) * (pick(2) ? 1e-300 : 1.0);
    case 5: return random_text();
    case 6: {
      json a = json::array();
      for (int i = 0, n = pick(5); i < n; ++i) a.push_back(random_json(rng, depth - 1));
      return a;
    }
    default: {
      json o = json::object();
      for (int i = 0, n = pick(5); i < n; ++i) o[random_text()] = random_json(rng, depth - 1);
      return o;
    }
  }
}

Envelope random_envelope(std::mt19937_64& rng) {
  Envelope e;
  e.command = kCommands[rng() % kCommands.size()];
  e.job = rng() % 3 == 0 ? std::string() : std::to_string(rng() % 1000000000000ULL);
  e.body = json::object();
  for (int i = 0, n = static_cast<int>(rng() % 6); i < n; ++i) e.body[std::to_string(i).insert(0, 1, 'k')] = random_json(rng, 4);
  // The bytes frame: always for CHECKPOINT, sometimes for WORK (a checkpoint to resume from).
  if (proto::needs_payload(e.command) || (proto::takes_payload(e.command) && rng() % 2 == 0))
    e.payload = random_bytes(rng, 3000) + "x";
  return e;
}

// A ROUTER and a DEALER connected over inproc, as the coordinator and a worker or client.
struct Pair {
  zmq::context_t context;
  zmq::socket_t router{context, zmq::socket_type::router};
  zmq::socket_t dealer{context, zmq::socket_type::dealer};
  std::string dealer_id = std::string("\0dealer\xff", 8);  // binary, like ZeroMQ's own ids
  Pair() {
    for (auto* s : {&router, &dealer}) s->set(zmq::sockopt::linger, 0);
    router.set(zmq::sockopt::router_mandatory, 1);  // an unroutable reply fails loudly here
    dealer.set(zmq::sockopt::routing_id, dealer_id);
    router.bind("inproc://envelope-fuzz");
    dealer.connect("inproc://envelope-fuzz");
  }
  static bool readable(zmq::socket_t& s, long ms) {
    zmq::pollitem_t items[] = {{s.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 1, std::chrono::milliseconds(ms));
    return (items[0].revents & ZMQ_POLLIN) != 0;
  }
};

void send_raw(zmq::socket_t& s, const std::vector<std::string>& frames) {
  for (std::size_t i = 0; i < frames.size(); ++i)
    s.send(zmq::buffer(frames[i]), i + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
}

TEST(EnvelopeFuzz, DecodeThrowsOnlyProtocolErrorWithSafeText) {
  std::mt19937_64 rng(kSeed);
  int refused = 0, accepted = 0;
  for (int i = 0; i < 5000; ++i) {
    const auto frames = to_messages(hostile_frames(rng));
    const std::size_t first = i % 7 == 0 ? 1 : 0;  // as a ROUTER would call it, too
    try {
      const Envelope e = proto::decode(frames, first);
      ++accepted;
      EXPECT_TRUE(e.body.is_object());
      EXPECT_EQ(json::parse(proto::encode_body(e.body)), e.body);
    } catch (const ProtocolError& err) {
      ++refused;
      expect_safe_text(err.what());
    } catch (const std::exception& err) {
      ADD_FAILURE() << "case " << i << ": not a ProtocolError: " << proto::printable(err.what(), 200);
    } catch (...) {
      ADD_FAILURE() << "case " << i << ": a non-standard exception";
    }
  }
  EXPECT_GT(refused, 3000);
  EXPECT_GT(accepted, 10);  // the generator also makes some well-formed messages
}

TEST(EnvelopeFuzz, EveryHandMadeHostileBodyIsRefusedOrParsed) {
  for (const auto& body : hostile_bodies()) {
    for (const auto& job : hostile_jobs()) {
      const auto frames =
          to_messages({std::string(proto::kProtocol), std::string(1, static_cast<char>(Command::Request)), job, body});
      try {
        const Envelope e = proto::decode(frames);
        EXPECT_TRUE(e.body.is_object());
        EXPECT_TRUE(job.empty() || job.find_first_not_of("0123456789") == std::string::npos) << job;
      } catch (const ProtocolError& err) {
        expect_safe_text(err.what());
      } catch (const std::exception& err) {
        ADD_FAILURE() << proto::printable(body, 40) << ": " << proto::printable(err.what(), 200);
      }
    }
  }
}

TEST(EnvelopeFuzz, SpecificRefusals) {
  const auto decode_error = [](std::vector<std::string> frames) -> std::string {
    try {
      proto::decode(to_messages(frames));
    } catch (const ProtocolError& e) {
      return e.what();
    }
    return "(accepted)";
  };
  const std::string tag(proto::kProtocol), request(1, '\x20');
  EXPECT_NE(decode_error({tag, request, "", "1e99999"}).find("malformed JSON body"), std::string::npos);
  EXPECT_NE(decode_error({tag, request, "", std::string(5000, '7')}).find("malformed JSON body"), std::string::npos);
  const std::string utf8 = decode_error({tag, request, "", "{\"x\": \"\xff\"}"});
  EXPECT_NE(utf8.find("malformed JSON body"), std::string::npos);
  EXPECT_NE(utf8.find("\\xff"), std::string::npos) << utf8;  // quoted, escaped
  EXPECT_NE(decode_error({"\xff\xfe", request, "", "{}"}).find("unknown protocol tag '\\xff\\xfe'"), std::string::npos);
  EXPECT_NE(decode_error({tag, "\x7f", "", "{}"}).find("unknown command frame"), std::string::npos);
  EXPECT_NE(decode_error({tag, "", "", "{}"}).find("unknown command frame"), std::string::npos);
  EXPECT_NE(decode_error({tag, request, "x1", "{}"}).find("job frame must be a decimal id"), std::string::npos);
  EXPECT_NE(decode_error({tag, request, "99999999999999999999", "{}"}).find("job frame"), std::string::npos);
  EXPECT_NE(decode_error({tag, request, "", std::string(100000, '[')}).find("nested deeper"), std::string::npos);
  EXPECT_NE(decode_error({tag, request, "", "[]"}).find("must be an object"), std::string::npos);
  EXPECT_NE(decode_error({}).find("expected 4 frames (tag, command, job, body), got 0"), std::string::npos);
  EXPECT_NE(decode_error({tag, request, "", "{}", ""}).find("got 5"), std::string::npos);
  // The bytes frame (docs/SERVICE.md, Protocol): a CHECKPOINT must have it, a WORK may, no
  // other command; its bytes are taken as they are (binary, not UTF-8).
  const std::string checkpoint(1, '\x07'), work(1, '\x10');
  EXPECT_NE(decode_error({tag, checkpoint, "3", "{}"}).find("CHECKPOINT without its bytes frame"), std::string::npos);
  EXPECT_EQ(decode_error({tag, checkpoint, "3", "{}", std::string("\0\xff\xfe", 3)}), "(accepted)");
  EXPECT_EQ(proto::decode(to_messages({tag, checkpoint, "3", "{}", std::string("\0\xff", 2)})).payload,
            std::string("\0\xff", 2));
  EXPECT_EQ(decode_error({tag, work, "3", "{}"}), "(accepted)");
  EXPECT_EQ(decode_error({tag, work, "3", "{}", "PDMCKPT1"}), "(accepted)");
  EXPECT_NE(decode_error({tag, std::string(1, '\x04'), "3", "{}", "x"}).find("for RESULT, got 5"), std::string::npos);
  EXPECT_NE(decode_error({tag, checkpoint, "3", "{}", "x", "y"}).find("got 6"), std::string::npos);
  // A ROUTER's view with only the routing id, and a `first` past the end.
  EXPECT_THROW(proto::decode(to_messages({"peer"}), 1), ProtocolError);
  EXPECT_THROW(proto::decode(to_messages({"peer"}), 5), ProtocolError);
  EXPECT_EQ(decode_error({tag, request, "", "{\"a\":" + std::string(64, '[') + std::string(64, ']') + "}"}),
            "(accepted)");
  // Strict JSON (io/json_text.hpp): a duplicate key, bytes after the body.
  EXPECT_NE(decode_error({tag, request, "", "{\"op\": \"jobs\", \"op\": \"submit\"}"}).find("duplicate key \"op\" at /op"),
            std::string::npos);
  EXPECT_NE(decode_error({tag, request, "", std::string("{}\0{}", 5)}).find("NUL byte"), std::string::npos);
}

TEST(EnvelopeFuzz, HostileFramesThroughRouterAndDealer) {
  Pair p;
  std::mt19937_64 rng(kSeed + 1);
  int errors = 0;
  for (int i = 0; i < 2000; ++i) {
    auto frames = hostile_frames(rng);
    if (frames.empty()) frames.push_back("");  // a message has at least one frame
    send_raw(p.dealer, frames);
    ASSERT_TRUE(Pair::readable(p.router, 5000)) << "case " << i;
    proto::Routed routed;
    try {
      routed = proto::receive_routed(p.router);
    } catch (const std::exception& e) {
      FAIL() << "case " << i << ": receive_routed threw " << proto::printable(e.what(), 200);
    }
    ASSERT_EQ(routed.peer, p.dealer_id);
    // Answer as the broker does: the error text inside a JSON body, to the same peer.
    Envelope answer{Command::Reply, "", {{"ok", true}}};
    if (!routed.envelope) {
      ++errors;
      expect_safe_text(routed.error);
      answer = {Command::Error, "", {{"error", "protocol error: " + routed.error}, {"code", "bad_request"}}};
    }
    ASSERT_NO_THROW(proto::send_to(p.router, routed.peer, answer)) << "case " << i;
    // The other way: the DEALER decodes the answer, then a hostile message from the ROUTER.
    auto reply = proto::receive(p.dealer, 5000);
    ASSERT_TRUE(reply) << "case " << i;
    EXPECT_EQ(reply->command, answer.command);
    EXPECT_EQ(reply->body, answer.body);
    auto back = hostile_frames(rng);
    back.insert(back.begin(), p.dealer_id);
    if (back.size() == 1) back.push_back("");
    send_raw(p.router, back);
    try {
      (void)proto::receive(p.dealer, 5000);
    } catch (const ProtocolError& e) {
      expect_safe_text(e.what());
    } catch (const std::exception& e) {
      FAIL() << "case " << i << ": receive threw " << proto::printable(e.what(), 200);
    }
  }
  EXPECT_GT(errors, 1000);
}

TEST(EnvelopeFuzz, ValidEnvelopesRoundTripBothWays) {
  Pair p;
  std::mt19937_64 rng(kSeed + 2);
  for (int i = 0; i < 1000; ++i) {
    const Envelope e = random_envelope(rng);
    proto::send(p.dealer, e);
    ASSERT_TRUE(Pair::readable(p.router, 5000));
    const auto routed = proto::receive_routed(p.router);
    ASSERT_TRUE(routed.envelope) << routed.error;
    EXPECT_EQ(routed.peer, p.dealer_id);
    EXPECT_EQ(routed.envelope->command, e.command);
    EXPECT_EQ(routed.envelope->job, e.job);
    EXPECT_EQ(routed.envelope->body, e.body) << e.body.dump();
    EXPECT_EQ(routed.envelope->payload, e.payload);
    proto::send_to(p.router, routed.peer, e);
    const auto back = proto::receive(p.dealer, 5000);
    ASSERT_TRUE(back);
    EXPECT_EQ(back->command, e.command);
    EXPECT_EQ(back->job, e.job);
    EXPECT_EQ(back->body, e.body);
    EXPECT_EQ(back->payload, e.payload);
  }
}

TEST(EnvelopeFuzz, IllFormedUtf8InAnOutgoingBodyIsReplacedAndTheMessageGoesWhole) {
  Pair p;
  // What a sender may build from raw bytes: an exception text quoting a file name, a peer id.
  const Envelope bad{Command::Error, "7", {{"error", std::string("bad \xff\xfe byte")}, {"peer", p.dealer_id}}};
  ASSERT_NO_THROW(proto::send_to(p.router, p.dealer_id, bad));
  ASSERT_NO_THROW(proto::send_to(p.router, p.dealer_id, {Command::Reply, "8", {{"next", 1}}}));
  auto first = proto::receive(p.dealer, 5000);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->command, Command::Error);
  EXPECT_EQ(first->job, "7");
  EXPECT_EQ(first->body["error"], "bad \xef\xbf\xbd\xef\xbf\xbd byte");  // U+FFFD twice
  auto second = proto::receive(p.dealer, 5000);
  ASSERT_TRUE(second);  // not glued to a half-sent first message
  EXPECT_EQ(second->job, "8");
  EXPECT_EQ(second->body, (json{{"next", 1}}));
  // And from the DEALER side.
  ASSERT_NO_THROW(proto::send(p.dealer, {Command::Failed, "", {{"error", std::string("\xc0\xaf")}}}));
  ASSERT_TRUE(Pair::readable(p.router, 5000));
  const auto routed = proto::receive_routed(p.router);
  ASSERT_TRUE(routed.envelope) << routed.error;
  EXPECT_EQ(routed.envelope->body["error"], "\xef\xbf\xbd\xef\xbf\xbd");
}

TEST(EnvelopeFuzz, AFailedSendLeavesNoHalfMessage) {
  Pair p;
  // ROUTER_MANDATORY: a reply to an unknown peer fails on its first frame; nothing of it
  // may stay queued in front of the next message.
  EXPECT_THROW(proto::send_to(p.router, "nobody", {Command::Reply, "", {{"lost", true}}}), zmq::error_t);
  proto::send_to(p.router, p.dealer_id, {Command::Reply, "", {{"kept", true}}});
  const auto e = proto::receive(p.dealer, 5000);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->body, (json{{"kept", true}}));
}

TEST(EnvelopeText, ValidUtf8AndPrintable) {
  EXPECT_EQ(proto::valid_utf8("plain \xc3\xa9 \xf0\x9f\x98\x80"), "plain \xc3\xa9 \xf0\x9f\x98\x80");
  EXPECT_EQ(proto::valid_utf8("a\xff" "b"), "a\\xffb");
  EXPECT_EQ(proto::valid_utf8("\xc0\xaf"), "\\xc0\\xaf");          // overlong
  EXPECT_EQ(proto::valid_utf8("\xed\xa0\x80"), "\\xed\\xa0\\x80");  // surrogate
  EXPECT_EQ(proto::valid_utf8("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");  // above U+10FFFF
  EXPECT_EQ(proto::valid_utf8("\xe2\x82"), "\\xe2\\x82");          // cut short
  EXPECT_EQ(proto::printable(std::string("\0ab\\", 4)), "\\x00ab\\x5c");
  EXPECT_EQ(proto::printable("abcdef", 3), "abc...(6 bytes)");
}

}  // namespace
