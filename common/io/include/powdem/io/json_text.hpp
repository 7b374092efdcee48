#pragma once
// Strict JSON text (RFC 8259) for specs and other documents people write, and for the wire.
// nlohmann::json::parse accepts what a spec must not: a key given twice (the last wins), bytes
// after the value once a NUL byte ends the input for its lexer, numbers that overflow
// (out_of_range, not parse_error), any depth. This parser refuses each with a message that
// names the key or the byte, and reads integers written 60.0 or 1e2 as the integers they are
// (JSON Schema draft 7: an integer is a number without a fractional part), so that a schema's
// "type": "integer" accepts them (docs/SERVICE.md, "Bad input").
#include <cstddef>
#include <string>
#include <string_view>
#include <nlohmann/json.hpp>

namespace powdem::io {

struct StrictJsonOptions {
  // A number with a zero fractional part within the range of a 64-bit integer becomes that
  // integer. Off for documents whose numbers keep their written type (results on the wire).
  bool integral_numbers_as_integers = true;
  int max_depth = 64;  // deepest container (the root's depth is 0); deeper is refused (recursive consumers)
  // Refuse U+0000 in any string or key (a path "a\u0000/etc/passwd" would open "a"; an error
  // message holding one would be cut there). The offending pointer is named with \u0000.
  bool refuse_nul_strings = true;
};

// Parses exactly one JSON value (whitespace around it only). Throws nlohmann::json::parse_error
// (what() names the byte and, for a duplicate key, its JSON pointer) for everything refused:
// syntax, ill-formed UTF-8, a duplicate key, bytes after the value (NUL included), a number
// that overflows a double, nesting deeper than max_depth, U+0000 in a string.
nlohmann::json parse_strict_json(std::string_view text, const StrictJsonOptions& options = {});

// A JSON pointer (RFC 6901: ~0, ~1) made printable: control characters, NUL included, as \u00XX.
std::string printable_pointer(const std::string& pointer);

// The pointer of the first key or string value that holds U+0000, or "" if there is none
// (for JSON that did not come through parse_strict_json, e.g. a spec inside a wire body).
std::string find_nul_string(const nlohmann::json& value);

// Every number with a zero fractional part within the 64-bit integer range becomes an
// integer, in place (what parse_strict_json does while parsing).
void integral_numbers_to_integers(nlohmann::json& value);

}  // namespace powdem::io
