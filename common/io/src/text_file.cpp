#include "powdem/io/text_file.hpp"

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace powdem::io {

namespace fs = std::filesystem;

void write_text_file(const std::string& path, std::string_view text) {
  // Unique per process and per call, so concurrent writers (two workers filling the packing
  // cache, threads of one process) never share a temporary.
  static std::atomic<unsigned long> counter{0};
  const std::string tmp = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  auto fail = [&](const std::string& why) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot write: " + why);
  };
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) fail(std::strerror(errno));
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    f.flush();
    if (!f) fail(errno ? std::strerror(errno) : "write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) fail(ec.message());
}

std::string read_text_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open for reading");
  std::ostringstream text;
  text << f.rdbuf();
  if (f.bad()) throw std::runtime_error(path + ": read error");
  return text.str();
}

std::string read_input_file(const std::string& path, const InputLimits& limits) {
  // O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) throw std::runtime_error(path + ": cannot open for reading: " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw std::runtime_error(path + ": cannot stat: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw std::runtime_error(path + ": not a regular file");
  if (static_cast<unsigned long long>(st.st_size) > limits.max_bytes)
    throw std::runtime_error(path + ": " + std::to_string(st.st_size) + " bytes, at most " +
                             std::to_string(limits.max_bytes) + " are read");
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  std::string text;
  char buffer[65536];
  while (true) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw std::runtime_error(path + ": read error: " + std::strerror(errno));
    if (n == 0) break;
    if (text.size() + std::size_t(n) > limits.max_bytes)  // grew while read
      throw std::runtime_error(path + ": more than " + std::to_string(limits.max_bytes) + " bytes");
    text.append(buffer, std::size_t(n));
  }
  std::size_t line = 1, start = 0;
  for (std::size_t i = 0; i <= text.size(); ++i) {
    if (i < text.size() && text[i] == '\0')
      throw std::runtime_error(path + ":" + std::to_string(line) + ": NUL byte (not a text file)");
    if (i == text.size() || text[i] == '\n') {
      if (i - start > limits.max_line)
        throw std::runtime_error(path + ":" + std::to_string(line) + ": line of " + std::to_string(i - start) +
                                 " bytes, at most " + std::to_string(limits.max_line));
      ++line;
      start = i + 1;
    }
  }
  return text;
}

}  // namespace powdem::io
