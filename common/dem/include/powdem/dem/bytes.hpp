#pragma once
// Little binary writer and reader for checkpoints (System::save_state, the scenes' loop
// states): plain values and vectors of trivially copyable values appended in order, read
// back in the same order. Values are stored in the host's byte order; a checkpoint carries a
// byte-order mark and is refused on a host of the other order (checkpoints move between the
// workers of one cluster, not between architectures). No files here: bytes in, bytes out.
#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>
#include "powdem/dem/types.hpp"

namespace powdem::dem {

// Values stored as their bytes: trivially copyable types, and Eigen's fixed-size vectors
// and matrices of doubles (plain arrays with a user-written copy constructor).
template <class T>
inline constexpr bool raw_bytes_v = std::is_trivially_copyable_v<T>;
template <>
inline constexpr bool raw_bytes_v<Vec3> = true;
template <>
inline constexpr bool raw_bytes_v<Eigen::Matrix3d> = true;
static_assert(sizeof(Vec3) == 3 * sizeof(double) && sizeof(Eigen::Matrix3d) == 9 * sizeof(double));

// A checkpoint that cannot be read: truncated, corrupt, of another version, or not matching
// what it is restored into. what() says which.
struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// FNV-1a, 64 bits: the checksum of a checkpoint (detects truncation and bit rot, not an
// adversary).
inline std::uint64_t fnv1a(std::span<const std::uint8_t> bytes, std::uint64_t h = 0xcbf29ce484222325ull) {
  for (std::uint8_t b : bytes) {
    h ^= b;
    h *= 0x100000001b3ull;
  }
  return h;
}

class ByteWriter {
 public:
  template <class T>
  void put(const T& v) {
    static_assert(raw_bytes_v<T>);
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    out_.insert(out_.end(), p, p + sizeof(T));
  }
  template <class T>
  void put_vector(const std::vector<T>& v) {
    static_assert(raw_bytes_v<T>);
    put<std::uint64_t>(v.size());
    const auto* p = reinterpret_cast<const std::uint8_t*>(v.data());
    out_.insert(out_.end(), p, p + v.size() * sizeof(T));
  }
  void put_bytes(std::span<const std::uint8_t> b) {
    put<std::uint64_t>(b.size());
    out_.insert(out_.end(), b.begin(), b.end());
  }
  void put_string(const std::string& s) {
    put<std::uint64_t>(s.size());
    out_.insert(out_.end(), s.begin(), s.end());
  }
  // A magic of exactly 8 characters, a format version and the byte-order mark.
  void header(const char (&magic)[9], std::uint32_t version) {
    for (int k = 0; k < 8; ++k) out_.push_back(std::uint8_t(magic[k]));
    put<std::uint32_t>(version);
    put<std::uint32_t>(0x01020304u);
  }
  // Appends the checksum of everything written so far and returns the bytes.
  std::vector<std::uint8_t> finish() {
    const std::uint64_t h = fnv1a(out_);
    put(h);
    return std::move(out_);
  }
  std::vector<std::uint8_t>& bytes() { return out_; }

 private:
  std::vector<std::uint8_t> out_;
};

class ByteReader {
 public:
  // `what` names the data in error messages (e.g. "engine state").
  ByteReader(std::span<const std::uint8_t> in, std::string what) : in_(in), what_(std::move(what)) {}

  template <class T>
  T get() {
    static_assert(raw_bytes_v<T>);
    need(sizeof(T));
    T v{};
    std::memcpy(static_cast<void*>(&v), in_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  template <class T>
  void get(T& v) { v = get<T>(); }
  template <class T>
  void get_vector(std::vector<T>& v) {
    static_assert(raw_bytes_v<T>);
    const std::uint64_t n = get<std::uint64_t>();
    if (n > (in_.size() - pos_) / (sizeof(T) ? sizeof(T) : 1)) fail("a vector runs past the end");
    v.resize(std::size_t(n));
    if (n) std::memcpy(static_cast<void*>(v.data()), in_.data() + pos_, std::size_t(n) * sizeof(T));
    pos_ += std::size_t(n) * sizeof(T);
  }
  std::span<const std::uint8_t> get_bytes() {
    const std::uint64_t n = get<std::uint64_t>();
    if (n > in_.size() - pos_) fail("a block runs past the end");
    auto s = in_.subspan(pos_, std::size_t(n));
    pos_ += std::size_t(n);
    return s;
  }
  std::string get_string() {
    const auto b = get_bytes();
    return std::string(b.begin(), b.end());
  }
  // Checks the checksum (the last 8 bytes), the magic, the byte order and the version
  // (exactly `version`: an older or newer layout is refused, not guessed at).
  void header(const char (&magic)[9], std::uint32_t version) {
    if (in_.size() < 8 + 4 + 4 + 8) fail("too short (" + std::to_string(in_.size()) + " bytes)");
    if (std::memcmp(in_.data(), magic, 8) != 0) fail("not a " + what_ + " (wrong magic)");
    std::uint64_t stored;
    std::memcpy(&stored, in_.data() + in_.size() - 8, 8);
    if (fnv1a(in_.first(in_.size() - 8)) != stored) fail("checksum mismatch (truncated or corrupt)");
    in_ = in_.first(in_.size() - 8);
    pos_ = 8;
    const auto v = get<std::uint32_t>();
    if (get<std::uint32_t>() != 0x01020304u) fail("written on a host of the other byte order");
    if (v != version)
      fail("format version " + std::to_string(v) + ", this build reads version " + std::to_string(version));
  }
  bool at_end() const { return pos_ == in_.size(); }
  void expect_end() {
    if (!at_end()) fail(std::to_string(in_.size() - pos_) + " unread bytes at the end");
  }
  [[noreturn]] void fail(const std::string& why) const { throw CheckpointError(what_ + ": " + why); }

 private:
  void need(std::size_t n) {
    if (n > in_.size() - pos_) fail("truncated");
  }
  std::span<const std::uint8_t> in_;
  std::size_t pos_ = 0;
  std::string what_;
};

}  // namespace powdem::dem
