// Files named by a job spec (sample files, read by workers): io::read_input_file reads only
// regular files (a device or a FIFO is refused without blocking), bounded in size and line
// length, without NUL bytes; the xyzr and sample-file readers go through it.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>
#include "powdem/io/sample_file.hpp"
#include "powdem/io/text_file.hpp"
#include "powdem/io/xyzr.hpp"

namespace {

namespace io = powdem::io;
namespace fs = std::filesystem;

struct Dir {
  fs::path path = fs::temp_directory_path() / ("powdem-input-" + std::to_string(::getpid()));
  Dir() { fs::create_directories(path); }
  ~Dir() { fs::remove_all(path); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name, std::ios::binary) << text;
    return (path / name).string();
  }
};

std::string refusal(const std::string& path, const io::InputLimits& limits = {}) {
  try {
    io::read_input_file(path, limits);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(InputFile, OnlyRegularFilesBoundedInSizeAndLineLength) {
  Dir d;
  const std::string ok = d.write("ok.xyzr", "0 0 0 1e-7\n1e-7 0 0 1e-7\n");
  EXPECT_EQ(io::read_input_file(ok), "0 0 0 1e-7\n1e-7 0 0 1e-7\n");
  EXPECT_EQ(refusal("/dev/zero"), "/dev/zero: not a regular file");
  EXPECT_EQ(refusal("/dev/null"), "/dev/null: not a regular file");
  EXPECT_EQ(refusal(d.path.string()), d.path.string() + ": not a regular file");
  const std::string fifo = (d.path / "fifo").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(refusal(fifo), fifo + ": not a regular file");  // and it did not wait for a writer
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  EXPECT_NE(refusal(d.path.string() + "/missing").find("missing: cannot open for reading: No such file"), std::string::npos);
  const std::string big = d.write("big", std::string(2000, '1') + "\n");
  EXPECT_EQ(refusal(big, {1000, 4096}), big + ": 2001 bytes, at most 1000 are read");
  EXPECT_EQ(refusal(big, {4096, 1500}), big + ":1: line of 2000 bytes, at most 1500");
  const std::string nul = d.write("nul", std::string("0 0 0 1\n0 0\0 1 1\n", 17));
  EXPECT_EQ(refusal(nul), nul + ":2: NUL byte (not a text file)");
  // The readers of the formats use it.
  EXPECT_EQ(io::read_xyzr(ok).x.size(), 2u);
  try {
    io::read_xyzr("/dev/zero");
    ADD_FAILURE() << "read /dev/zero";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "/dev/zero: not a regular file");
  }
  const std::string long_line = d.write("long.xyzr", "# " + std::string(5000, 'x') + "\n0 0 0 1e-7\n");
  try {
    io::read_xyzr(long_line);
    ADD_FAILURE() << "read a 5002-byte line";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), long_line + ":1: line of 5002 bytes, at most 4096");
  }
  EXPECT_THROW(io::load_sample("/dev/zero"), std::runtime_error);
  // A sample-file header cannot make the reader reserve what it claims.
  const std::string liar = d.write("liar.sample", "format=powdem-sample\nversion=1\nparticles=999999999999\nbonds=0\nparticles:\n");
  EXPECT_THROW(io::load_sample(liar), std::runtime_error);
}

}  // namespace
