#pragma once
// Whole-file text output and input with errors that name the file: the one place the
// writers (xyzr, sample, VTK, curve CSV, result.json, gnuplot scripts) open files.
#include <string>
#include <string_view>

namespace powdem::io {

// Writes `text` to a temporary file beside `path` (same folder, so the rename cannot cross
// file systems), then renames it over `path`: a reader never sees half a file, and a
// failed write leaves the old file as it was. Throws std::runtime_error
// "PATH: cannot write: REASON"; the temporary is removed.
void write_text_file(const std::string& path, std::string_view text);

// The whole file; throws std::runtime_error "PATH: cannot open for reading" or
// "PATH: read error".
std::string read_text_file(const std::string& path);

// Input files that come from a job spec (sample files, read by a worker): a regular file
// only (not a device such as /dev/zero, a FIFO or a socket: opened without blocking, then
// checked), at most max_bytes, no line longer than max_line bytes, no NUL byte. Throws
// std::runtime_error naming the file and the rule.
struct InputLimits {
  std::size_t max_bytes = 256u << 20;  // 256 MiB: 100000 particles take about 8 MB
  std::size_t max_line = 4096;
};
std::string read_input_file(const std::string& path, const InputLimits& limits = {});

}  // namespace powdem::io
