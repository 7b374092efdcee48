#pragma once
// Plain "x y z r" text, one particle per line, SI metres (docs/FORMATS.md). Lines starting
// with '#' (after blanks) and blank lines are ignored; numbers are written with 17
// significant digits so a round trip is exact.
#include <string>
#include <vector>

#include <Eigen/Core>

namespace powdem::io {

struct XyzrData {
  std::vector<Eigen::Vector3d> x;
  std::vector<double> r;
};

// comment: optional header text, each of its lines written after "# ".
// Throws std::runtime_error naming the file if it cannot be written or sizes differ.
void write_xyzr(const std::string& path, const std::vector<Eigen::Vector3d>& x, const std::vector<double>& r,
                const std::string& comment = {});

// Throws std::runtime_error naming the file and line for a malformed line (not 4 numbers,
// non-positive or non-finite radius, non-finite coordinate).
XyzrData read_xyzr(const std::string& path);

}  // namespace powdem::io
