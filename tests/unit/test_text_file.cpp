// write_text_file / read_text_file: the one file writer of common/io (temporary + rename).
#include <filesystem>
#include <gtest/gtest.h>
#include <unistd.h>
#include "powdem/io/text_file.hpp"

namespace {

namespace fs = std::filesystem;
using powdem::io::read_text_file;
using powdem::io::write_text_file;

struct Folder {
  fs::path path = fs::temp_directory_path() / ("powdem-text-file-" + std::to_string(::getpid()));
  Folder() { fs::create_directories(path); }
  ~Folder() { fs::remove_all(path); }
  std::size_t entries() const { return static_cast<std::size_t>(std::distance(fs::directory_iterator(path), {})); }
};

TEST(TextFile, WritesReplacesAndLeavesNoTemporary) {
  Folder d;
  const std::string f = (d.path / "a.txt").string();
  write_text_file(f, "first\n");
  EXPECT_EQ(read_text_file(f), "first\n");
  write_text_file(f, std::string("bytes\0kept\r\n", 12));
  EXPECT_EQ(read_text_file(f), std::string("bytes\0kept\r\n", 12));
  write_text_file(f, "");
  EXPECT_EQ(read_text_file(f), "");
  EXPECT_EQ(d.entries(), 1u);  // no .tmp left behind
}

TEST(TextFile, FailuresNameTheFile) {
  Folder d;
  const std::string missing = (d.path / "no-such-folder" / "x.csv").string();
  try {
    write_text_file(missing, "x");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(missing + ": cannot write: ", 0), 0u) << e.what();
  }
  // A folder in the way of the rename: the old content stays, the temporary is removed.
  fs::create_directories(d.path / "taken");
  fs::create_directories(d.path / "taken" / "inside");
  EXPECT_THROW(write_text_file((d.path / "taken").string(), "x"), std::runtime_error);
  EXPECT_TRUE(fs::is_directory(d.path / "taken" / "inside"));
  EXPECT_EQ(d.entries(), 1u);
  EXPECT_THROW(read_text_file(missing), std::runtime_error);
}

}  // namespace
