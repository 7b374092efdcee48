#include "powdem/daemon/daemon.hpp"
#include "powdem/io/cost_estimate.hpp"

#include <csignal>
#include <spdlog/spdlog.h>

namespace powdem::daemon {

namespace {
StopFlags g_flags;  // static storage: signal handlers may only touch lock-free atomics
void on_signal(int) {
  if (g_flags.stop) g_flags.abort = true;
  g_flags.stop = true;
}
}  // namespace

void add_common_options(CLI::App& app, CommonOptions& options, const std::string& heartbeat_help) {
  app.add_option("--heartbeat-ms", options.heartbeat_ms, heartbeat_help)
      ->capture_default_str()->check(CLI::Range(10, 600000));
  app.add_option("--log-level", options.log_level, "trace, debug, info, warn, error, critical, off")
      ->capture_default_str()->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
}

std::optional<int> parse(CLI::App& app, int argc, char** argv, const CommonOptions& options) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  spdlog::set_level(spdlog::level::from_str(options.log_level));
  return std::nullopt;
}

StopFlags& install_stop_signals() {
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  return g_flags;
}

std::string check_curve_files(const std::string& key_file, const std::string& key_flag, const std::string& peer_file,
                              const std::string& peer_flag, bool required) {
  if (key_file.empty() && peer_file.empty() && !required) return {};
  if (!key_file.empty() && !peer_file.empty()) return {};
  return "CURVE needs both " + key_flag + " and " + peer_flag;
}

std::optional<proto::KeyPair> load_keypair(const std::string& file) {
  if (file.empty()) return std::nullopt;
  return proto::read_keypair(file);
}

std::optional<std::size_t> parse_checkpoint_limit(const std::string& text) {
  try {
    const double bytes = io::parse_bytes(text);
    if (!(bytes >= 1)) throw std::invalid_argument("must be at least 1 byte, got " + text);
    return static_cast<std::size_t>(bytes);
  } catch (const std::invalid_argument& e) {
    spdlog::error("--max-checkpoint-bytes: {}", e.what());
    return std::nullopt;
  }
}

}  // namespace powdem::daemon
