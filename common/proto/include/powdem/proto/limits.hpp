#pragma once
// Byte limits of the keys and strings of a spec (issue 10, docs/SERVICE.md, Bad input):
// checked before the schema, so that no error message echoes a megabyte key or value and no
// field is stored unbounded. The schema's own maxLength (e.g. `name`, 200) stays the rule
// of its field; these bound every other key and string.
#include <cstddef>
#include <string>
#include <nlohmann/json.hpp>
#include "powdem/proto/envelope.hpp"

namespace powdem::proto {

inline constexpr std::size_t kMaxSpecKeyBytes = 128;      // no schema key is longer than 40
inline constexpr std::size_t kMaxSpecStringBytes = 4096;  // a path (sample_file) fits PATH_MAX

// The bytes frame of a CHECKPOINT (and of a WORK that carries one back), by default: a
// checkpoint is about 150 bytes per particle plus 25-65 per pair (docs/FORMATS.md,
// "Checkpoints"), ~18 MB for a 50000-particle compaction, so this leaves room for the schema's
// largest samples. Both daemons take --max-checkpoint-bytes; a worker does not send a larger
// one and the coordinator refuses one, each with a log line. Only this frame is so large: the
// JSON body of every message stays what it was.
inline constexpr std::size_t kMaxCheckpointBytes = std::size_t(256) << 20;  // 256 MiB

// "" if every key and string of `value` is within the limits, else the first offender:
// "/crush/KEY...: key of N bytes, at most 128" or "/sample/sample_file: string of N bytes,
// at most 4096" (a long key is shown by its first 32 bytes, printable).
inline std::string oversized_field(const nlohmann::json& value, const std::string& at = "",
                                   std::size_t max_key = kMaxSpecKeyBytes,
                                   std::size_t max_string = kMaxSpecStringBytes) {
  if (value.is_string()) {
    const std::size_t n = value.get_ref<const std::string&>().size();
    if (n > max_string)
      return (at.empty() ? "(root)" : at) + ": string of " + std::to_string(n) + " bytes, at most " +
             std::to_string(max_string);
    return {};
  }
  if (value.is_array()) {
    for (std::size_t i = 0; i < value.size(); ++i)
      if (auto e = oversized_field(value[i], at + "/" + std::to_string(i), max_key, max_string); !e.empty()) return e;
    return {};
  }
  if (!value.is_object()) return {};
  for (const auto& [key, sub] : value.items()) {
    if (key.size() > max_key)
      return at + "/" + printable(key, 32) + "...: key of " + std::to_string(key.size()) + " bytes, at most " +
             std::to_string(max_key);
    if (auto e = oversized_field(sub, at + "/" + valid_utf8(key), max_key, max_string); !e.empty()) return e;
  }
  return {};
}

}  // namespace powdem::proto
