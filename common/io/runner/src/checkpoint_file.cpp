// The runner's checkpoint envelope (docs/FORMATS.md, "Checkpoints") and checkpoint files.
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <unistd.h>
#include "checkpoint_envelope.hpp"
#include "powdem/dem/bytes.hpp"
#include "powdem/io/test_types.hpp"

namespace powdem::io {

using nlohmann::json;

namespace {
constexpr char kMagic[9] = "PDMCKPT1";
constexpr std::uint32_t kVersion = 1;

std::string sys_error(const std::string& path, const char* what) {
  return path + ": " + what + ": " + std::strerror(errno);
}
}  // namespace

std::uint64_t spec_hash(const json& spec) {
  const std::string test = spec.at("test").get<std::string>();
  const TestType* type = find_test_type(test);
  if (!type) throw SpecError("/test: this runner has no test type '" + test + "'");
  const std::string text = type->full_spec(spec).dump();
  return dem::fnv1a({reinterpret_cast<const std::uint8_t*>(text.data()), text.size()});
}

namespace detail {

std::vector<std::uint8_t> wrap_checkpoint(const CheckpointSummary& s, std::span<const std::uint8_t> scene) {
  dem::ByteWriter w;
  w.header(kMagic, kVersion);
  w.put_string(s.test);
  w.put(s.spec_hash);
  w.put(s.step);
  w.put(s.strain);
  w.put(s.strain_max);
  w.put_bytes(scene);
  return w.finish();
}

std::span<const std::uint8_t> unwrap_checkpoint(std::span<const std::uint8_t> bytes, CheckpointSummary& s) {
  try {
    dem::ByteReader r(bytes, "checkpoint");
    r.header(kMagic, kVersion);
    s.test = r.get_string();
    r.get(s.spec_hash);
    r.get(s.step);
    r.get(s.strain);
    r.get(s.strain_max);
    const auto scene = r.get_bytes();
    r.expect_end();
    s.bytes = bytes.size();
    return scene;
  } catch (const dem::CheckpointError& e) {
    throw CheckpointError(e.what());
  }
}

}  // namespace detail

CheckpointSummary checkpoint_summary(std::span<const std::uint8_t> bytes) {
  CheckpointSummary s;
  detail::unwrap_checkpoint(bytes, s);
  return s;
}

void write_checkpoint_file(const std::string& path, std::span<const std::uint8_t> bytes) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw RunError(sys_error(tmp, "cannot create"));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string err = sys_error(tmp, "cannot write");
      ::close(fd);
      ::unlink(tmp.c_str());
      throw RunError(err);
    }
    done += std::size_t(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string err = sys_error(tmp, "cannot flush");
    ::unlink(tmp.c_str());
    throw RunError(err);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = sys_error(path, "cannot rename the new checkpoint over");
    ::unlink(tmp.c_str());
    throw RunError(err);
  }
  // The rename itself is durable once the folder is flushed.
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

std::vector<std::uint8_t> read_checkpoint_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    throw CheckpointError(errno == ENOENT ? path + ": no checkpoint there (written by --checkpoint-every)"
                                          : sys_error(path, "cannot open"));
  std::vector<std::uint8_t> out;
  std::uint8_t buf[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const std::string err = sys_error(path, "cannot read");
      ::close(fd);
      throw CheckpointError(err);
    }
    if (n == 0) break;
    out.insert(out.end(), buf, buf + n);
  }
  ::close(fd);
  return out;
}

}  // namespace powdem::io
