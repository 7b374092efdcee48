#pragma once
// A self-describing sample file (docs/FORMATS.md, "powdem-sample"): a text header of
// key=value lines (format, version, units, counts, free metadata), then a particle table
// "id x y z r" and a bond table "i j a_b d0" (i, j are particle ids). Numbers have 17
// significant digits, so save then load is bit-exact.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace powdem::io {

struct SampleBond {
  std::uint64_t i = 0, j = 0;  // particle ids
  double a_b = 0.0;            // bridge radius (m)
  double d0 = 0.0;             // centre distance when the bridge formed (m)
  bool operator==(const SampleBond&) const = default;
};

struct SampleFile {
  std::vector<std::uint64_t> id;   // stable ids, one per particle
  std::vector<Eigen::Vector3d> x;  // centres (m)
  std::vector<double> r;           // radii (m)
  std::vector<SampleBond> bonds;
  // Free metadata, written in this order (e.g. bond_state=aggregate, seed=42,
  // relative_density=0.65). Keys: [A-Za-z0-9_.-]+, not a reserved key; values: one line.
  std::vector<std::pair<std::string, std::string>> meta;

  std::optional<std::string> meta_value(const std::string& key) const;
};

inline constexpr int sample_format_version = 1;

// Throws std::runtime_error naming the file: sizes differ, duplicate ids, a bond naming an
// unknown id, a bad metadata key, or the file cannot be written.
void save_sample(const std::string& path, const SampleFile& sample);

// Throws std::runtime_error naming the file and line: wrong format or version, counts that
// do not match the tables, malformed rows, unknown ids in bonds, truncated file.
SampleFile load_sample(const std::string& path);

}  // namespace powdem::io
