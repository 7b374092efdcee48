#pragma once
// Locale-independent number text for the output formats: %.17g-equivalent (every double
// round-trips bit for bit) and strict parsing with file:line in the error.
#include <charconv>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>

namespace powdem::io::detail {

inline void append_double(std::string& out, double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 17);
  out.append(buf, res.ptr);
}

inline std::string format_double(double v) {
  std::string s;
  append_double(s, v);
  return s;
}

[[noreturn]] inline void parse_error(const std::string& file, std::size_t line, const std::string& what) {
  throw std::runtime_error(file + ":" + std::to_string(line) + ": " + what);
}

// "'tok' <what>" built by appends (GCC 12 gives a false -Wrestrict on "'" + std::string).
[[noreturn]] inline void token_error(const std::string& file, std::size_t line, std::string_view tok, const char* what) {
  std::string msg;
  msg.reserve(tok.size() + 48);
  msg.append(1, '\'').append(tok).append("' ").append(what);
  parse_error(file, line, msg);
}

// The whole token must be a number.
inline double parse_double(std::string_view tok, const std::string& file, std::size_t line) {
  double v = 0.0;
  const char* first = tok.data();
  if (!tok.empty() && tok.front() == '+') ++first;  // from_chars rejects a leading '+'
  const auto res = std::from_chars(first, tok.data() + tok.size(), v);
  if (res.ec != std::errc() || res.ptr != tok.data() + tok.size() || tok.empty()) {
    token_error(file, line, tok, "is not a number");
  }
  return v;
}

inline std::uint64_t parse_uint(std::string_view tok, const std::string& file, std::size_t line) {
  std::uint64_t v = 0;
  const auto res = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (res.ec != std::errc() || res.ptr != tok.data() + tok.size() || tok.empty()) {
    token_error(file, line, tok, "is not a non-negative integer");
  }
  return v;
}

// Splits on blanks (spaces, tabs, CR).
template <class Out>
void split_blank(std::string_view s, Out& out) {
  out.clear();
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
    const std::size_t b = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t' && s[i] != '\r') ++i;
    if (i > b) out.emplace_back(s.substr(b, i - b));
  }
}

}  // namespace powdem::io::detail
