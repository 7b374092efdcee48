// The strict JSON parser (common/io/src/json_text.cpp) and the spec files read through it:
// every refusal of issue 10's "Specs" list names what is wrong, and only that.
#include <gtest/gtest.h>
#include "powdem/io/json_text.hpp"
#include "powdem/io/spec.hpp"

namespace {

using nlohmann::json;
using powdem::io::parse_strict_json;

// The parse_error text for `text`, or "" when it parses.
std::string refusal(std::string_view text, const powdem::io::StrictJsonOptions& options = {}) {
  try {
    parse_strict_json(text, options);
  } catch (const json::parse_error& e) {
    return e.what();
  }
  return {};
}

std::string spec_refusal(std::string_view text) {
  try {
    const json spec = powdem::io::parse_json_text(text, "spec.json");
    powdem::io::check_job_spec(spec);
  } catch (const powdem::io::SpecError& e) {
    return e.what();
  }
  return {};
}

TEST(JsonText, ValidTextParsesAsNlohmannDoes) {
  const std::string text = R"({"a": [1, -2, 3.5, "x\u00e9", true, null, {}], "b": {"c": 18446744073709551615}})";
  EXPECT_EQ(parse_strict_json(text), json::parse(text));
  EXPECT_EQ(parse_strict_json("  7 \n"), json(7));
}

TEST(JsonText, DuplicateKeysAreRefusedNamingTheKey) {
  EXPECT_NE(refusal(R"({"a": 1, "a": 2})").find("duplicate key \"a\" at /a"), std::string::npos) << refusal(R"({"a":1,"a":2})");
  const std::string nested = refusal(R"({"numerics": {"dt_safety": 0.1, "skin": 0.1, "dt_safety": 0.2}})");
  EXPECT_NE(nested.find("duplicate key \"dt_safety\" at /numerics/dt_safety"), std::string::npos) << nested;
  EXPECT_NE(refusal(R"([{"x": 1}, {"y": 1, "y": 1}])").find("at /1/y"), std::string::npos);
  // The same key in two objects is no duplicate.
  EXPECT_EQ(refusal(R"({"a": {"k": 1}, "b": {"k": 1}})"), "");
}

TEST(JsonText, BytesAfterTheValueAreRefused) {
  EXPECT_NE(refusal(std::string("{}\0{\"a\": 1}", 11)).find("NUL byte at byte 3"), std::string::npos);
  EXPECT_NE(refusal(std::string("{}\0", 3)).find("bytes after the JSON value"), std::string::npos);
  EXPECT_NE(refusal("{} {}").find("expected end of input"), std::string::npos) << refusal("{} {}");
  EXPECT_NE(refusal("{} x").find("parse error"), std::string::npos);
}

TEST(JsonText, OverflowingNumbersAreParseErrors) {
  EXPECT_NE(refusal("{\"diameter\": 1e99999}").find("overflow"), std::string::npos) << refusal("{\"diameter\": 1e99999}");
  EXPECT_NE(refusal("[" + std::string(5000, '9') + "]").find("overflow"), std::string::npos);
  EXPECT_NE(refusal("-1e400").find("overflow"), std::string::npos);
}

TEST(JsonText, IntegralNumbersAreIntegers) {
  const json j = parse_strict_json(R"({"a": 60.0, "b": 1e2, "c": 0.5, "d": -3.0, "e": 1e300})");
  EXPECT_TRUE(j["a"].is_number_integer());
  EXPECT_EQ(j["a"], 60);
  EXPECT_TRUE(j["b"].is_number_integer());
  EXPECT_EQ(j["b"], 100);
  EXPECT_TRUE(j["c"].is_number_float());
  EXPECT_EQ(j["d"], -3);
  EXPECT_TRUE(j["e"].is_number_float());  // beyond the 64-bit range: stays a number
  powdem::io::StrictJsonOptions keep;
  keep.integral_numbers_as_integers = false;
  EXPECT_TRUE(parse_strict_json("60.0", keep).is_number_float());
}

TEST(JsonText, DepthIsBounded) {
  EXPECT_NE(refusal(std::string(5000, '[') + std::string(5000, ']')).find("nested deeper than 64"), std::string::npos);
  EXPECT_EQ(refusal(std::string(65, '[') + std::string(65, ']')), "");  // depths 0..64
  EXPECT_NE(refusal(std::string(66, '[') + std::string(66, ']')), "");
}

TEST(JsonText, NulInStringsAndKeysIsRefusedNamedInFull) {
  const std::string key = refusal(R"({"colour\u0000red": 1})");
  EXPECT_NE(key.find("colour\\u0000red"), std::string::npos) << key;
  const std::string path = refusal(R"({"sample": {"sample_file": "a\u0000/etc/passwd"}})");
  EXPECT_NE(path.find("/sample/sample_file"), std::string::npos) << path;
  EXPECT_EQ(powdem::io::find_nul_string(json{{"a", {{"b", std::string("x\0y", 3)}}}}), "/a/b");
  EXPECT_EQ(powdem::io::find_nul_string(json{{std::string("k\0", 2), 1}}), "/k\\u0000");
  EXPECT_EQ(powdem::io::find_nul_string(json{{"a", 1}}), "");
}

// Through the spec reader: each refusal is a SpecError naming the file once (exit 3 in the
// client), and integers written as 60.0 or 1e2 pass the schema's "type": "integer".
TEST(JsonText, SpecFilesAreReadStrictly) {
  const std::string base = R"("test": "crush", "bond_state": "agglomerate", "diameter": 1e-7)";
  EXPECT_EQ(spec_refusal("{" + base + R"(, "particles": 60.0, "replicas": 1e1})"), "");
  const std::string dup = spec_refusal("{" + base + R"(, "diameter": 2e-7})");
  EXPECT_NE(dup.find("duplicate key \"diameter\""), std::string::npos) << dup;
  const std::string overflow = spec_refusal("{" + base + R"(, "material": {"E": 1e99999}})");
  EXPECT_EQ(overflow.rfind("spec.json: ", 0), 0u) << overflow;
  EXPECT_EQ(overflow.find("spec.json", 1), std::string::npos) << overflow;  // once
  EXPECT_NE(overflow.find("overflow"), std::string::npos) << overflow;
  EXPECT_NE(spec_refusal("{" + base + std::string("}\0junk", 6)).find("NUL byte"), std::string::npos);
  EXPECT_NE(spec_refusal("{" + base + R"(, "particles": 60.5})").find("/particles"), std::string::npos);
}

}  // namespace
