#include "powdem/io/json_text.hpp"

#include <cmath>
#include <cstdint>
#include <iterator>
#include <memory>
#include <set>
#include <vector>

namespace powdem::io {

using nlohmann::json;

namespace {

// An input iterator over the text that records how far the lexer has read, so that an
// event the SAX interface reports without a position (a duplicate key) can name its byte.
struct CountingIterator {
  using iterator_category = std::input_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;
  const char* at = nullptr;
  const char* begin = nullptr;
  std::size_t* read = nullptr;
  reference operator*() const { return *at; }
  CountingIterator& operator++() {
    ++at;
    *read = static_cast<std::size_t>(at - begin);
    return *this;
  }
  CountingIterator operator++(int) {
    CountingIterator old = *this;
    ++*this;
    return old;
  }
  bool operator==(const CountingIterator& o) const { return at == o.at; }
  bool operator!=(const CountingIterator& o) const { return at != o.at; }
};

std::string escape_pointer_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

bool integral(double v) {
  // [-2^63, 2^63): every double in it with a zero fractional part is an exact int64.
  return std::isfinite(v) && std::trunc(v) == v && v >= -9223372036854775808.0 && v < 9223372036854775808.0;
}

json as_number(double v, bool integers) {
  if (integers && integral(v)) return static_cast<std::int64_t>(v);
  return v;
}

// Builds the DOM like nlohmann's own SAX DOM parser, refusing what the strict rules refuse.
class StrictBuilder {
 public:
  StrictBuilder(const StrictJsonOptions& options, const std::size_t& read) : options_(options), read_(read) {}
  json result;

  bool null() { return put(nullptr); }
  bool boolean(bool v) { return put(v); }
  bool number_integer(json::number_integer_t v) { return put(v); }
  bool number_unsigned(json::number_unsigned_t v) { return put(v); }
  bool number_float(json::number_float_t v, const std::string& text) {
    if (!std::isfinite(v)) fail("number " + text.substr(0, 40) + (text.size() > 40 ? "..." : "") + " at " + here() +
                                " overflows a double");
    return put(as_number(v, options_.integral_numbers_as_integers));
  }
  bool string(std::string& v) {
    if (options_.refuse_nul_strings && v.find('\0') != std::string::npos)
      fail("string at " + here() + " holds U+0000 (NUL), which no field accepts");
    return put(std::move(v));
  }
  bool binary(json::binary_t&) { return fail("binary values are not JSON"); }
  bool start_object(std::size_t) { return open(json::object()); }
  bool key(std::string& k) {
    Frame& f = stack_.back();
    f.key = k;
    if (options_.refuse_nul_strings && k.find('\0') != std::string::npos)
      fail("key " + printable_pointer(escape_pointer_token(k)) + " at " + here() +
           " holds U+0000 (NUL), which no field name does");
    if (!f.keys.insert(k).second)
      fail("duplicate key \"" + printable_pointer(escape_pointer_token(k)) + "\" at " + here() +
           " (each key may appear once in an object)");
    return true;
  }
  bool end_object() { return close(); }
  bool start_array(std::size_t) { return open(json::array()); }
  bool end_array() { return close(); }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception& ex) {
    // Syntax, ill-formed UTF-8, number overflow (out_of_range 406): one exception type.
    std::string what = ex.what();
    if (const auto at = what.find("] "); what.rfind("[json.exception.", 0) == 0 && at != std::string::npos)
      what = what.substr(at + 2);
    throw json::parse_error::create(101, read_, what, nullptr);
  }

 private:
  struct Frame {
    json* value;
    std::string key;             // the current key (objects)
    std::set<std::string> keys;  // keys seen (objects)
  };

  std::string here() const {
    std::string p;
    for (std::size_t i = 0; i < stack_.size(); ++i) {
      const Frame& f = stack_[i];
      // An array below the top holds the open container as its last element; the top one
      // is about to receive the value being read.
      if (f.value->is_object()) p += "/" + escape_pointer_token(f.key);
      else p += "/" + std::to_string(f.value->size() - (i + 1 < stack_.size() ? 1 : 0));
    }
    return p.empty() ? std::string("(root)") : printable_pointer(p);
  }
  bool fail(const std::string& what) { throw json::parse_error::create(101, read_, what, nullptr); }
  json* slot(json&& v) {
    if (stack_.empty()) {
      result = std::move(v);
      return &result;
    }
    json& parent = *stack_.back().value;
    if (parent.is_array()) {
      parent.push_back(std::move(v));
      return &parent.back();
    }
    json& child = parent[stack_.back().key];
    child = std::move(v);
    return &child;
  }
  bool put(json&& v) {
    slot(std::move(v));
    return true;
  }
  bool open(json&& container) {
    // Depth 0 is the root container, as nlohmann's parser callback counts (max_depth + 1 open).
    if (static_cast<int>(stack_.size()) > options_.max_depth)
      fail("nested deeper than " + std::to_string(options_.max_depth) + " levels at " + here());
    json* p = slot(std::move(container));
    stack_.push_back({p, {}, {}});
    return true;
  }
  bool close() {
    stack_.pop_back();
    return true;
  }

  const StrictJsonOptions& options_;
  const std::size_t& read_;
  std::vector<Frame> stack_;
};

}  // namespace

std::string printable_pointer(const std::string& pointer) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned char c : pointer) {
    if (c < 0x20 || c == 0x7f) {
      out += "\\u00";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

json parse_strict_json(std::string_view text, const StrictJsonOptions& options) {
  // nlohmann's lexer takes a NUL byte for the end of the input, so "{}\0anything" would
  // pass: no JSON text holds a raw NUL (inside strings control characters must be escaped).
  if (const auto nul = text.find('\0'); nul != std::string_view::npos)
    throw json::parse_error::create(101, nul + 1,
                                    "a NUL byte at byte " + std::to_string(nul + 1) +
                                        (nul > 0 && text.find_first_not_of(" \t\r\n") < nul
                                             ? " (bytes after the JSON value are refused)"
                                             : " (not JSON text)"),
                                    nullptr);
  std::size_t read = 0;
  StrictBuilder builder(options, read);
  const CountingIterator first{text.data(), text.data(), &read}, last{text.data() + text.size(), text.data(), &read};
  json::sax_parse(first, last, &builder, json::input_format_t::json, /*strict=*/true);
  return std::move(builder.result);
}

std::string find_nul_string(const json& value) {
  if (value.is_string()) return value.get_ref<const std::string&>().find('\0') != std::string::npos ? "(root)" : "";
  struct Walk {
    static std::string at(const json& v, const std::string& p) {
      if (v.is_string()) return v.get_ref<const std::string&>().find('\0') != std::string::npos ? p : std::string();
      if (v.is_array()) {
        for (std::size_t i = 0; i < v.size(); ++i)
          if (auto r = at(v[i], p + "/" + std::to_string(i)); !r.empty()) return r;
      }
      if (v.is_object()) {
        for (const auto& [k, child] : v.items()) {
          const std::string here = p + "/" + escape_pointer_token(k);
          if (k.find('\0') != std::string::npos) return here;
          if (auto r = at(child, here); !r.empty()) return r;
        }
      }
      return {};
    }
  };
  const std::string p = Walk::at(value, "");
  return p.empty() ? p : printable_pointer(p);
}

void integral_numbers_to_integers(json& value) {
  if (value.is_number_float()) {
    value = as_number(value.get<double>(), true);
  } else if (value.is_structured()) {
    for (auto& child : value) integral_numbers_to_integers(child);
  }
}

}  // namespace powdem::io
