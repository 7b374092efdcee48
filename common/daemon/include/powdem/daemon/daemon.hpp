#pragma once
// What powdemd and powdem-worker do alike before their loops start: the options both take
// (--log-level, --heartbeat-ms), parsing with the daemons' exit codes, the stop signals,
// and the CURVE key files given on the command line.
#include <atomic>
#include <optional>
#include <string>
#include <CLI/CLI.hpp>
#include "powdem/proto/security.hpp"

namespace powdem::daemon {

// Exit codes of both daemons (docs/SERVICE.md).
inline constexpr int kExitOk = 0, kExitError = 1, kExitUsage = 2;

struct CommonOptions {
  std::string log_level = "info";  // trace, debug, info, warn, error, critical, off
  int heartbeat_ms = 1000;         // heartbeat interval, both ways
  double heartbeat_s() const { return heartbeat_ms / 1000.0; }
};

// Adds --log-level (checked against spdlog's names: an unknown one is a usage error, not
// silence) and --heartbeat-ms (10 ms to 10 min). `heartbeat_help` says whose interval it is.
void add_common_options(CLI::App& app, CommonOptions& options, const std::string& heartbeat_help);

// Parses the command line and sets the log level. Returns std::nullopt to go on, or the
// exit code to return now: 0 after --help, kExitUsage for bad arguments.
std::optional<int> parse(CLI::App& app, int argc, char** argv, const CommonOptions& options);

// SIGTERM and SIGINT: the first sets `stop`, any later one also sets `abort` (a worker
// cancels its replica then; the coordinator has nothing to abort).
struct StopFlags {
  std::atomic<bool> stop{false};
  std::atomic<bool> abort{false};
};
// Installs the handlers (once) and returns the flags they set.
StopFlags& install_stop_signals();

// CURVE needs an own key pair and the peer's key(s): both files or neither. Returns "" when
// the pair is consistent, else the message to log (then exit kExitUsage). `required`: keys
// are mandatory (the coordinator on a non-loopback address).
std::string check_curve_files(const std::string& key_file, const std::string& key_flag, const std::string& peer_file,
                              const std::string& peer_flag, bool required = false);

// --max-checkpoint-bytes of both daemons: a size as io::parse_bytes reads it ("256MiB"), at
// least one byte. The bytes, or std::nullopt after logging why (then exit kExitUsage).
std::optional<std::size_t> parse_checkpoint_limit(const std::string& text);

// The key pair in `file` (from `powdem keygen`), or std::nullopt when no file is given.
// Throws std::runtime_error naming the file.
std::optional<proto::KeyPair> load_keypair(const std::string& file);

}  // namespace powdem::daemon
