// Schema validation of job specs and results (valijson), with messages naming the JSON
// pointer and the rule broken. The schema is the judge; `explain` only finds the words.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
// GCC 12 at -O3 reports a false -Wrestrict inside valijson's JSON pointer code (the
// $ref resolution), a system header this file only instantiates.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>
#pragma GCC diagnostic pop
#include "powdem/io/spec.hpp"
#include "powdem/io/json_text.hpp"
#include "powdem/io/schema_texts.hpp"  // generated at build time from schemas/

namespace powdem::io {
namespace {

using nlohmann::json;

std::string fmt_number(double x) {
  std::ostringstream out;
  out << x;
  return out.str();
}

std::string pointer_label(const std::string& pointer) { return pointer.empty() ? "(root)" : pointer; }

std::string type_name(const json& v) {
  if (v.is_number_integer() || v.is_number_unsigned()) return "integer";
  if (v.is_number_float()) return "number";
  return v.type_name();
}

bool has_type(const json& v, const std::string& type) {
  if (type == "object") return v.is_object();
  if (type == "array") return v.is_array();
  if (type == "string") return v.is_string();
  if (type == "boolean") return v.is_boolean();
  if (type == "number") return v.is_number();
  if (type == "integer") return v.is_number_integer() || v.is_number_unsigned();
  if (type == "null") return v.is_null();
  return false;
}

std::string explain(const json& root, const json& schema, const json& value, const std::string& pointer);

// A local reference "#/definitions/name" resolved against the root document.
const json& resolve(const json& root, const json& schema) {
  if (!schema.contains("$ref")) return schema;
  const std::string ref = schema["$ref"].get<std::string>();
  if (ref.rfind("#/", 0) != 0) return schema;
  return root.at(json::json_pointer(ref.substr(1)));
}

// The conditional rules of "allOf" (draft 7 if/then/else, e.g. a test block required for
// its test and refused for the others), decided with explain itself.
std::string explain_conditions(const json& root, const json& schema, const json& value, const std::string& pointer) {
  for (const auto& part : schema.value("allOf", json::array())) {
    if (!part.contains("if")) {
      if (auto e = explain(root, part, value, pointer); !e.empty()) return e;
      continue;
    }
    const bool holds = explain(root, part["if"], value, pointer).empty();
    const char* branch = holds ? "then" : "else";
    if (!part.contains(branch)) continue;
    if (auto e = explain(root, part[branch], value, pointer); !e.empty()) return e;
  }
  return {};
}

// First rule of `schema` broken by `value` at `pointer`, as "pointer: rule"; "" if none.
std::string explain(const json& root, const json& schema_in, const json& value, const std::string& pointer) {
  const json& schema = resolve(root, schema_in);
  const std::string at = pointer_label(pointer) + ": ";
  if (schema.contains("type") && !has_type(value, schema["type"].get<std::string>()))
    return at + "must be of type " + schema["type"].get<std::string>() + ", got " + type_name(value);
  if (schema.contains("const") && schema["const"] != value)
    return at + "must be " + schema["const"].dump() + ", got " + value.dump();
  if (schema.contains("enum")) {
    bool found = false;
    for (const auto& e : schema["enum"]) found = found || e == value;
    if (!found) return at + "must be one of " + schema["enum"].dump() + ", got " + value.dump();
  }
  if (schema.contains("not") && explain(root, schema["not"], value, pointer).empty()) {
    // The one "not" the schemas use: a test block given for another test.
    const json& n = schema["not"];
    if (n.contains("required") && n["required"].size() == 1 && n.size() == 1)
      return pointer + "/" + n["required"][0].get<std::string>() + ": not allowed here (the block of another test)";
    return at + "must not match " + n.dump() + " (not)";
  }
  if (value.is_number()) {
    const double x = value.get<double>();
    if (schema.contains("minimum") && !(x >= schema["minimum"].get<double>()))
      return at + "must be >= " + fmt_number(schema["minimum"]) + " (minimum), got " + value.dump();
    if (schema.contains("exclusiveMinimum") && !(x > schema["exclusiveMinimum"].get<double>()))
      return at + "must be > " + fmt_number(schema["exclusiveMinimum"]) + " (exclusiveMinimum), got " + value.dump();
    if (schema.contains("maximum") && !(x <= schema["maximum"].get<double>()))
      return at + "must be <= " + fmt_number(schema["maximum"]) + " (maximum), got " + value.dump();
    if (schema.contains("exclusiveMaximum") && !(x < schema["exclusiveMaximum"].get<double>()))
      return at + "must be < " + fmt_number(schema["exclusiveMaximum"]) + " (exclusiveMaximum), got " + value.dump();
  }
  if (value.is_string()) {
    const auto n = value.get<std::string>().size();
    if (schema.contains("minLength") && n < schema["minLength"].get<std::size_t>())
      return at + "must have at least " + schema["minLength"].dump() + " characters (minLength)";
    if (schema.contains("maxLength") && n > schema["maxLength"].get<std::size_t>())
      return at + "must have at most " + schema["maxLength"].dump() + " characters (maxLength)";
  }
  if (value.is_array()) {
    if (schema.contains("maxItems") && value.size() > schema["maxItems"].get<std::size_t>())
      return at + "must have at most " + schema["maxItems"].dump() + " items (maxItems)";
    if (schema.contains("items"))
      for (std::size_t i = 0; i < value.size(); ++i)
        if (auto e = explain(root, schema["items"], value[i], pointer + "/" + std::to_string(i)); !e.empty()) return e;
  }
  if (value.is_object()) {
    const json props = schema.value("properties", json::object());
    for (const auto& r : schema.value("required", json::array()))
      if (!value.contains(r.get<std::string>()))
        return pointer + "/" + r.get<std::string>() + ": required field is missing (required)";
    for (const auto& [key, v] : value.items()) {
      if (!props.contains(key)) {
        if (schema.value("additionalProperties", true) == false) {
          std::string allowed;
          for (const auto& [k, unused] : props.items()) {
            if (!allowed.empty()) allowed += ", ";
            allowed += k;
          }
          return pointer + "/" + key + ": unknown field (additionalProperties false; allowed: " + allowed + ")";
        }
        continue;
      }
      if (auto e = explain(root, props[key], v, pointer + "/" + key); !e.empty()) return e;
    }
  }
  return explain_conditions(root, schema, value, pointer);
}

// valijson's context ["<root>", "[material]", "[E]"] as a JSON pointer "/material/E".
std::string context_pointer(const std::vector<std::string>& context) {
  std::string out;
  for (const auto& c : context) {
    if (c == "<root>") continue;
    std::string part = c;
    if (part.size() >= 2 && part.front() == '[' && part.back() == ']') part = part.substr(1, part.size() - 2);
    if (part.size() >= 2 && part.front() == '"' && part.back() == '"') part = part.substr(1, part.size() - 2);
    out += '/';
    out += part;
  }
  return out;
}

struct CompiledSchema {
  json document;
  valijson::Schema schema;
  explicit CompiledSchema(std::string_view text) : document(json::parse(text)) {
    valijson::SchemaParser parser(valijson::SchemaParser::kDraft7);
    valijson::adapters::NlohmannJsonAdapter adapter(document);
    parser.populateSchema(adapter, schema);
  }
  // "" when valid, else the first broken rule.
  std::string check(const json& value) const {
    valijson::Validator validator(valijson::Validator::kStrongTypes);
    valijson::ValidationResults results;
    valijson::adapters::NlohmannJsonAdapter adapter(value);
    if (validator.validate(schema, adapter, &results)) return {};
    if (auto words = explain(document, document, value, ""); !words.empty()) return words;
    // No plain words found: report valijson's deepest error as is.
    valijson::ValidationResults::Error error, deepest;
    while (results.popError(error))
      if (error.context.size() >= deepest.context.size()) deepest = error;
    return pointer_label(context_pointer(deepest.context)) + ": " + deepest.description;
  }
};

const CompiledSchema& job_schema() {
  static const CompiledSchema compiled(job_schema_text());
  return compiled;
}
const CompiledSchema& result_schema() {
  static const CompiledSchema compiled(result_schema_text());
  return compiled;
}

}  // namespace

std::string_view job_schema_text() { return generated::kJobSchema; }
std::string_view result_schema_text() { return generated::kResultSchema; }

nlohmann::json parse_json_text(std::string_view text, std::string_view origin) {
  try {
    return parse_strict_json(text);  // json_text.hpp: duplicate keys, trailing bytes, overflow, depth
  } catch (const json::parse_error& e) {
    throw SpecError(std::string(origin) + ": malformed JSON at byte " + std::to_string(e.byte) + ": " + e.what());
  }
}

nlohmann::json read_json_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SpecError(path + ": cannot open file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_json_text(text.str(), path);
}

namespace {

enum class Fill { Stored, Everything };

// Fills the schema's "default"s into `value` (objects created as needed). Of the test
// blocks (the properties named in the "test" enum) only the spec's own is filled. Fill::Stored
// (what the coordinator keeps): under /numerics only the preset, and nothing under a test
// block's numerics, because the preset's values are layered on when the spec is parsed for a
// run and a filled-in default would wrongly count as an explicit override of the preset.
// Fill::Everything: every default, the numerics' too (the "default" preset).
void fill_defaults(const json& root, const json& schema_in, json& value, const std::string& pointer, Fill fill,
                   const std::string& test) {
  const json& schema = resolve(root, schema_in);
  if (!value.is_object() || !schema.contains("properties")) return;
  const json tests = root.at("properties").at("test").value("enum", json::array());
  for (const auto& [key, sub] : schema["properties"].items()) {
    const std::string here = pointer + "/" + key;
    if (pointer.empty() && key != test && std::find(tests.begin(), tests.end(), key) != tests.end()) continue;
    if (fill == Fill::Stored && ((pointer == "/numerics" && key != "preset") || pointer == "/" + test + "/numerics"))
      continue;
    if (!value.contains(key)) {
      if (sub.contains("default")) value[key] = sub["default"];
      // An absent opt-in block whose schema requires fields (e.g. `adaptive`) stays absent.
      else if (resolve(root, sub).value("type", "") == "object" && !resolve(root, sub).contains("required"))
        value[key] = json::object();
      else continue;
    }
    fill_defaults(root, sub, value[key], here, fill, test);
  }
}

json filled(const json& spec, Fill fill) {
  json out = spec;
  const json& doc = job_schema().document;
  fill_defaults(doc, doc, out, "", fill, spec.value("test", std::string()));
  return out;
}

}  // namespace

void check_job_spec(const nlohmann::json& spec) {
  // Loading knobs moved from the shared numerics into the test blocks: a key of the spec's
  // numerics that the core numerics lack and the numerics of its test's block have is said
  // to have moved there, rather than only to be unknown.
  if (spec.is_object() && spec.contains("numerics") && spec["numerics"].is_object() && spec.contains("test") &&
      spec["test"].is_string()) {
    const json& props = job_schema().document.at("properties");
    const std::string test = spec["test"].get<std::string>();
    const json core = props.at("numerics").at("properties");
    const json block = props.contains(test) ? props[test].value("properties", json::object()) : json::object();
    const json block_numerics = block.contains("numerics") ? block["numerics"].value("properties", json::object())
                                                           : json::object();
    for (const auto& [key, unused] : spec["numerics"].items())
      if (!core.contains(key) && block_numerics.contains(key))
        throw SpecError("/numerics/" + key + ": moved to /" + test + "/numerics/" + key +
                        " (numerics holds only the knobs every test type shares)");
  }
  if (auto error = job_schema().check(spec); !error.empty()) throw SpecError(error);
  // Rules across fields, which the schema cannot express; the values they compare are the
  // spec's or the schema's defaults (no default is repeated here).
  const json full = filled(spec, Fill::Everything);
  const json& sample = full.at("sample");
  const long long particles = full.at("particles").get<long long>();
  const long long packing = sample.at("packing_particles").get<long long>();
  if (!sample.contains("sample_file") && particles > packing)
    throw SpecError("/particles: must be <= /sample/packing_particles (" + std::to_string(packing) + "), got " +
                    std::to_string(particles));
  if (full.contains("crush")) {
    const json& crush = full["crush"];
    const double strain_max = crush.at("strain_max").get<double>();
    const json& snaps = crush.at("snapshot_strains");
    for (std::size_t i = 0; i < snaps.size(); ++i)
      if (snaps[i].get<double>() > strain_max)
        throw SpecError("/crush/snapshot_strains/" + std::to_string(i) + ": must be <= /crush/strain_max (" +
                        fmt_number(strain_max) + "), got " + snaps[i].dump());
  }
  if (full.contains("compact")) {
    const json& compact = full["compact"];
    if (sample.contains("sample_file"))
      throw SpecError("/sample/sample_file: not for test \"compact\" (the volume element's samples are cut from the packing)");
    const double packing_density = compact.at("packing_density").get<double>();
    const double final_density = compact.at("final_density").get<double>();
    const double initial_density = compact.at("numerics").at("initial_density").get<double>();
    if (!(final_density > packing_density))
      throw SpecError("/compact/final_density: must be > /compact/packing_density (" + fmt_number(packing_density) +
                      "), got " + fmt_number(final_density));
    if (!(initial_density < packing_density))
      throw SpecError("/compact/numerics/initial_density: must be < /compact/packing_density (" +
                      fmt_number(packing_density) + "), got " + fmt_number(initial_density));
    const json& snaps = compact.at("snapshot_densities");
    for (std::size_t i = 0; i < snaps.size(); ++i)
      if (snaps[i].get<double>() > final_density)
        throw SpecError("/compact/snapshot_densities/" + std::to_string(i) + ": must be <= /compact/final_density (" +
                        fmt_number(final_density) + "), got " + snaps[i].dump());
  }
}

nlohmann::json validate_job_spec(const nlohmann::json& spec) {
  check_job_spec(spec);
  return filled(spec, Fill::Stored);
}

nlohmann::json with_all_defaults(const nlohmann::json& spec) {
  check_job_spec(spec);
  return filled(spec, Fill::Everything);
}

std::string check_result(const nlohmann::json& result) { return result_schema().check(result); }

nlohmann::json without_timings(nlohmann::json r) {
  for (const char* k : {"wall_seconds", "particle_steps_per_second", "engine"}) r.erase(k);
  if (r.contains("numerics_used"))
    for (const char* k : {"prep_seconds", "pack_seconds", "compact_seconds"}) r["numerics_used"].erase(k);
  if (r.contains("compact") && r["compact"].contains("pack_stage")) r["compact"]["pack_stage"].erase("seconds");
  return r;
}

}  // namespace powdem::io
