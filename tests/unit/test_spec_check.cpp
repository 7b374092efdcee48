// Schema validation of job specs: every example is valid; bad input is refused with the
// JSON pointer of the field and the rule broken.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>
#include <gtest/gtest.h>
#include "powdem/io/spec.hpp"
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"  // GCC 12 false positive inside valijson (see spec_check.cpp)
#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validator.hpp>
#pragma GCC diagnostic pop

namespace {

using nlohmann::json;
using powdem::io::check_job_spec;
using powdem::io::SpecError;

json base() { return {{"test", "crush"}, {"bond_state", "agglomerate"}, {"diameter", 1e-7}}; }

// The message of the SpecError thrown by check_job_spec(spec), or "" if none.
std::string refusal(const json& spec) {
  try {
    check_job_spec(spec);
  } catch (const SpecError& e) {
    return e.what();
  }
  return {};
}

TEST(SpecCheck, EveryExampleIsValid) {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(POWDEM_SCHEMA_DIR "/examples")) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    const json spec = powdem::io::read_json_file(entry.path().string());
    EXPECT_EQ(refusal(spec), "");
    ++n;
  }
  EXPECT_GE(n, 4);
}

// schemas/studies: the study specs of `powdem study` (schemas/study.schema.json).
TEST(SpecCheck, EveryStudyExampleIsValid) {
  valijson::Schema schema;
  const json doc = powdem::io::read_json_file(POWDEM_SCHEMA_DIR "/study.schema.json");
  valijson::adapters::NlohmannJsonAdapter schema_adapter(doc);
  valijson::SchemaParser(valijson::SchemaParser::kDraft7).populateSchema(schema_adapter, schema);
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(POWDEM_SCHEMA_DIR "/studies")) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    const json study = powdem::io::read_json_file(entry.path().string());
    valijson::adapters::NlohmannJsonAdapter adapter(study);
    EXPECT_TRUE(valijson::Validator(valijson::Validator::kStrongTypes).validate(schema, adapter, nullptr));
    ++n;
  }
  EXPECT_GE(n, 1);
}

TEST(SpecCheck, MinimalSpecIsValid) { EXPECT_EQ(refusal(base()), ""); }

TEST(SpecCheck, EmbeddedSchemaIsTheFile) {
  const json file = powdem::io::read_json_file(POWDEM_SCHEMA_DIR "/job.schema.json");
  EXPECT_EQ(json::parse(powdem::io::job_schema_text()), file);
}

TEST(SpecCheck, NegativeDiameterNamesPointerAndRule) {
  json s = base();
  s["diameter"] = -1e-7;
  EXPECT_EQ(refusal(s), "/diameter: must be >= 1e-09 (minimum), got -1e-07");
}

TEST(SpecCheck, NegativeFriction) {
  json s = base();
  s["material"] = {{"mu", -0.1}};
  EXPECT_EQ(refusal(s), "/material/mu: must be >= 0 (minimum), got -0.1");
}

TEST(SpecCheck, ZeroReplicas) {
  json s = base();
  s["replicas"] = 0;
  EXPECT_EQ(refusal(s), "/replicas: must be >= 1 (minimum), got 0");
}

TEST(SpecCheck, AbsurdParticleCount) {
  json s = base();
  s["particles"] = 1000000000;
  EXPECT_EQ(refusal(s), "/particles: must be <= 100000 (maximum), got 1000000000");
}

TEST(SpecCheck, UnknownFieldAtTopAndNested) {
  json s = base();
  s["diamter"] = 1e-7;
  EXPECT_NE(refusal(s).find("/diamter: unknown field (additionalProperties false"), std::string::npos);
  s = base();
  s["numerics"] = {{"dt", 0.1}};
  EXPECT_NE(refusal(s).find("/numerics/dt: unknown field"), std::string::npos);
}

TEST(SpecCheck, WrongTypes) {
  json s = base();
  s["particles"] = "500";
  EXPECT_EQ(refusal(s), "/particles: must be of type integer, got string");
  s = base();
  s["particles"] = 500.5;
  EXPECT_EQ(refusal(s), "/particles: must be of type integer, got number");
  s = base();
  s["material"] = {{"platen_adhesion", 1}};
  EXPECT_EQ(refusal(s), "/material/platen_adhesion: must be of type boolean, got integer");
  EXPECT_EQ(refusal(json::array()), "(root): must be of type object, got array");
}

TEST(SpecCheck, EnumsAndRequired) {
  json s = base();
  s["bond_state"] = "sintered";
  EXPECT_EQ(refusal(s), R"(/bond_state: must be one of ["agglomerate","aggregate"], got "sintered")");
  s = base();
  s["test"] = "compact";
  EXPECT_NE(refusal(s).find("/test: must be one of"), std::string::npos);
  s = base();
  s.erase("diameter");
  EXPECT_EQ(refusal(s), "/diameter: required field is missing (required)");
}

TEST(SpecCheck, StrainLimitsAndCrossFieldRules) {
  json s = base();
  s["crush"] = {{"strain_max", 0.0}};
  EXPECT_EQ(refusal(s), "/crush/strain_max: must be > 0 (exclusiveMinimum), got 0.0");
  s["crush"] = {{"strain_max", 0.1}, {"snapshot_strains", {0.05, 0.2}}};
  EXPECT_EQ(refusal(s), "/crush/snapshot_strains/1: must be <= /crush/strain_max (0.1), got 0.2");
  s = base();
  s["particles"] = 5000;
  s["sample"] = {{"packing_particles", 1000}};
  EXPECT_EQ(refusal(s), "/particles: must be <= /sample/packing_particles (1000), got 5000");
  s["sample"]["sample_file"] = "/tmp/sample.xyzr";
  EXPECT_EQ(refusal(s), "");
}

TEST(SpecCheck, MalformedJsonNamesOrigin) {
  try {
    powdem::io::parse_json_text("{\"test\": \"crush\",", "job.json");
    FAIL() << "no error";
  } catch (const SpecError& e) {
    EXPECT_NE(std::string(e.what()).find("job.json: malformed JSON at byte"), std::string::npos) << e.what();
  }
  EXPECT_THROW(powdem::io::read_json_file("/nonexistent/spec.json"), SpecError);
}

TEST(SpecCheck, ResultSchema) {
  // The common core, then the crush block (required for test crush, refused for others).
  const json good = {{"test", "crush"}, {"seed", 3}, {"steps", 1000}, {"wall_seconds", 1.5},
                     {"particle_steps_per_second", 3e5}, {"particles", 500},
                     {"quasi_static", {{"ok", true}, {"force_imbalance_mean", 0.02}, {"imbalance_max", 0.15}}},
                     {"guards", {{"max_overlap", 0.05}, {"escaped", 0}}}, {"numerics_used", {{"time_step", 1e-12}}},
                     {"spec", json::object()}, {"packing", {{"fraction", 0.61}}},
                     {"crush", {{"strength", 1.5e6}, {"strain_at_strength", 0.02}, {"behaviour", "agglomerate"},
                                {"relative_density", 0.63}}}};
  EXPECT_EQ(powdem::io::check_result(good), "");
  json bad = good;
  bad["crush"].erase("strength");
  EXPECT_EQ(powdem::io::check_result(bad), "/crush/strength: required field is missing (required)");
  bad = good;
  bad["crush"]["strength"] = nullptr;  // a NaN strength serialises as null: never stored as a strength
  EXPECT_EQ(powdem::io::check_result(bad), "/crush/strength: must be of type number, got null");
  bad = good;
  bad.erase("crush");
  EXPECT_EQ(powdem::io::check_result(bad), "/crush: required field is missing (required)");
  bad = good;
  bad.erase("guards");
  EXPECT_EQ(powdem::io::check_result(bad), "/guards: required field is missing (required)");
  bad = good;
  bad["quasi_static"] = true;  // the version-1 layout
  EXPECT_EQ(powdem::io::check_result(bad), "/quasi_static: must be of type object, got boolean");
  bad = good;
  bad["strength"] = 1.5e6;  // a crush field at the top level
  EXPECT_NE(powdem::io::check_result(bad).find("/strength: unknown field"), std::string::npos);
  bad = good;
  bad["compact"] = json::object();  // an unknown test block
  EXPECT_NE(powdem::io::check_result(bad).find("/compact: unknown field"), std::string::npos);
  bad = good;
  bad["test"] = "compact";
  EXPECT_NE(powdem::io::check_result(bad), "");
}

TEST(SpecCheck, ATestBlockIsRefusedForAnotherTest) {
  // Only "crush" exists, so the rule is checked through the schema text itself: its test
  // blocks are exactly the test enum, each with an if/then/else on "test".
  const json schema = json::parse(powdem::io::job_schema_text());
  const json tests = schema["properties"]["test"]["enum"];
  ASSERT_EQ(schema["allOf"].size(), tests.size());
  for (std::size_t i = 0; i < tests.size(); ++i) {
    const std::string t = tests[i];
    EXPECT_TRUE(schema["properties"].contains(t)) << t;
    EXPECT_EQ(schema["allOf"][i]["if"]["properties"]["test"]["const"], t);
    EXPECT_EQ(schema["allOf"][i]["else"]["not"]["required"][0], t);
  }
  const json result = json::parse(powdem::io::result_schema_text());
  EXPECT_EQ(result["properties"]["test"]["enum"], tests);
  for (std::size_t i = 0; i < tests.size(); ++i) {
    const std::string t = tests[i];
    EXPECT_TRUE(result["properties"].contains(t)) << t;
    EXPECT_EQ(result["allOf"][i]["then"]["required"][0], t);
  }
}

}  // namespace

namespace {
TEST(SpecCheck, ValidateFillsSchemaDefaultsButNotPresetValues) {
  const json normal = powdem::io::validate_job_spec(
      {{"test", "crush"}, {"bond_state", "aggregate"}, {"diameter", 1e-8}, {"numerics", {{"dt_safety", 0.1}}}});
  EXPECT_EQ(normal["particles"], 500);
  EXPECT_EQ(normal["replicas"], 1);
  EXPECT_EQ(normal["seed"], 1);
  EXPECT_EQ(normal["material"]["E"], 200e9);
  EXPECT_EQ(normal["material"]["platen_adhesion"], true);
  EXPECT_EQ(normal["crush"]["strain_max"], 0.2);
  EXPECT_EQ(normal["sample"]["packing_particles"], 20000);
  EXPECT_EQ(normal["numerics"], (json{{"preset", "default"}, {"dt_safety", 0.1}}));
  EXPECT_FALSE(normal.contains("name"));
  EXPECT_EQ(powdem::io::validate_job_spec(normal), normal);
  EXPECT_THROW(powdem::io::validate_job_spec({{"test", "crush"}}), SpecError);
}
}  // namespace

namespace {
void leaf_fields(const json& props, const std::string& prefix, std::vector<std::string>& out) {
  for (const auto& [key, p] : props.items()) {
    if (p.value("type", "") == "object" && p.contains("properties")) leaf_fields(p["properties"], prefix + key + ".", out);
    else out.push_back(prefix + key);
  }
}

// docs/SERVICE.md's field table lists every field of the job schema (it once lacked
// numerics.inertial_number).
TEST(SpecCheck, ServiceDocListsEveryField) {
  std::ifstream in(POWDEM_SCHEMA_DIR "/../docs/SERVICE.md");
  ASSERT_TRUE(in);
  const std::string doc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> fields;
  const json schema = json::parse(powdem::io::job_schema_text());
  leaf_fields(schema["properties"], "", fields);
  EXPECT_GE(fields.size(), 30u);
  for (const auto& f : fields) EXPECT_NE(doc.find("| `" + f + "` |"), std::string::npos) << f;
}
}  // namespace
