// Parsing job specs into scene::CrushSpec: the schema's defaults filled, the preset layered
// before explicit numerics, the normalised spec round-trips, and the C++ struct defaults
// equal the schema's for every field.
#include <algorithm>
#include <filesystem>
#include <map>
#include <set>
#include <gtest/gtest.h>
#include "powdem/io/scene_spec.hpp"
#include "powdem/io/test_types.hpp"

namespace {

using nlohmann::json;
namespace io = powdem::io;
namespace scene = powdem::scene;

json base() { return {{"test", "crush"}, {"bond_state", "aggregate"}, {"diameter", 5e-8}}; }

TEST(SpecParse, DefaultsAreThoseOfModel) {
  const scene::CrushSpec s = io::parse_crush_spec(base());
  EXPECT_EQ(s.bond_state, scene::BondState::Aggregate);
  EXPECT_DOUBLE_EQ(s.diameter, 5e-8);
  EXPECT_EQ(s.particles, 500);
  EXPECT_EQ(s.seed, 1u);
  EXPECT_DOUBLE_EQ(s.material.E, 200e9);
  EXPECT_DOUBLE_EQ(s.material.nu, 0.3);
  EXPECT_DOUBLE_EQ(s.material.gamma, 1.0);
  EXPECT_DOUBLE_EQ(s.material.mu, 0.5);
  EXPECT_DOUBLE_EQ(s.material.sigma_b, 2e9);
  EXPECT_DOUBLE_EQ(s.material.bond_radius, 0.3);
  EXPECT_DOUBLE_EQ(s.crush.strain_max, 0.2);
  EXPECT_EQ(s.numerics.preset, "default");
}

TEST(SpecParse, ExplicitFieldsWin) {
  json j = base();
  j["bond_state"] = "agglomerate";
  j["particles"] = 200;
  j["seed"] = 42;
  j["material"] = {{"mu", 0.0}, {"platen_friction", false}};
  j["crush"] = {{"strain_max", 0.05}, {"snapshot_strains", {0.01, 0.02}}};
  j["sample"] = {{"packing_particles", 5000}};
  const scene::CrushSpec s = io::parse_crush_spec(j);
  EXPECT_EQ(s.bond_state, scene::BondState::Agglomerate);
  EXPECT_EQ(s.particles, 200);
  EXPECT_EQ(s.seed, 42u);
  EXPECT_DOUBLE_EQ(s.material.mu, 0.0);
  EXPECT_FALSE(s.material.platen_friction);
  EXPECT_DOUBLE_EQ(s.crush.strain_max, 0.05);
  EXPECT_EQ(s.crush.snapshot_strains, (std::vector<double>{0.01, 0.02}));
  EXPECT_EQ(s.sample.packing_particles, 5000);
}

TEST(SpecParse, PresetFirstThenExplicitNumerics) {
  scene::Numerics fast;
  scene::apply_preset(fast, "fast");
  scene::CrushNumerics fast_crush;
  scene::apply_crush_preset(fast_crush, "fast");
  json j = base();
  j["numerics"] = {{"preset", "fast"}};
  scene::CrushSpec s = io::parse_crush_spec(j);
  EXPECT_DOUBLE_EQ(s.crush.numerics.loading_rate, fast_crush.loading_rate);
  EXPECT_DOUBLE_EQ(s.numerics.dt_safety, fast.dt_safety);
  EXPECT_EQ(s.numerics.preset, "fast");
  j["numerics"]["dt_safety"] = 0.123;
  s = io::parse_crush_spec(j);
  EXPECT_DOUBLE_EQ(s.numerics.dt_safety, 0.123);
  EXPECT_DOUBLE_EQ(s.crush.numerics.loading_rate, fast_crush.loading_rate);
}

TEST(SpecParse, SchemaDefaultsMatchTheStructs) {
  // Every default of job.schema.json outside numerics equals the C++ default.
  json minimal = base();
  const json normal = io::validate_job_spec(minimal);
  EXPECT_EQ(normal["material"], io::crush_spec_to_json(io::parse_crush_spec(minimal))["material"]);
  json crush = io::crush_spec_to_json(io::parse_crush_spec(minimal))["crush"];
  crush["numerics"] = json::object();  // numerics are not filled in a normalised spec (the preset's are)
  EXPECT_EQ(normal["crush"], crush);
  EXPECT_EQ(normal["sample"], io::crush_spec_to_json(io::parse_crush_spec(minimal))["sample"]);
  EXPECT_EQ(normal["numerics"], (json{{"preset", "default"}}));
}

TEST(SpecParse, BadSpecThrowsSpecError) {
  json j = base();
  j["diameter"] = -1.0;
  EXPECT_THROW(io::parse_crush_spec(j), io::SpecError);
  EXPECT_THROW(io::validate_job_spec(j), io::SpecError);
}

TEST(SpecParse, NormalisedExamplesRoundTripAndStayValid) {
  for (const auto& entry : std::filesystem::directory_iterator(POWDEM_SCHEMA_DIR "/examples")) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    const json spec = io::read_json_file(entry.path().string());
    const json normal = io::validate_job_spec(spec);
    EXPECT_NO_THROW(io::check_job_spec(normal));
    EXPECT_EQ(normal["replicas"], spec.value("replicas", 1));
    EXPECT_EQ(io::validate_job_spec(normal), normal);  // idempotent
    // The schema's defaults are those of the test's spec struct: filling them changes nothing.
    const io::TestType* type = io::find_test_type(spec.at("test").get<std::string>());
    ASSERT_NE(type, nullptr);
    const json full = type->full_spec(spec);
    EXPECT_EQ(type->full_spec(normal), full);
    // And the fully expanded spec parses to itself.
    EXPECT_EQ(type->full_spec(full), full);
  }
}

}  // namespace

namespace {
TEST(SpecParse, EveryPresetExpandsToAValidSpec) {
  for (const char* preset : {"default", "fast", "reference"}) {
    SCOPED_TRACE(preset);
    json j = base();
    j["numerics"] = {{"preset", preset}};
    const json full = io::crush_spec_to_json(io::parse_crush_spec(j));
    EXPECT_NO_THROW(io::check_job_spec(full));
    EXPECT_EQ(full["numerics"]["preset"], preset);
  }
}
}  // namespace

namespace {
TEST(SpecParse, CrushLoadingKnobsUnderNumericsAreRefusedWithTheirNewPlace) {
  json j = base();
  j["numerics"] = {{"loading_rate", 1e-5}};
  try {
    io::check_job_spec(j);
    FAIL() << "accepted numerics.loading_rate";
  } catch (const io::SpecError& e) {
    EXPECT_EQ(std::string(e.what()),
              "/numerics/loading_rate: moved to /crush/numerics/loading_rate (numerics holds only the knobs every test "
              "type shares)");
  }
  j["numerics"] = json::object();
  j["crush"] = {{"numerics", {{"loading_rate", 1e-5}, {"stop_at_strength", true}}}};
  const scene::CrushSpec s = io::parse_crush_spec(j);
  EXPECT_DOUBLE_EQ(s.crush.numerics.loading_rate, 1e-5);
  EXPECT_TRUE(s.crush.numerics.stop_at_strength);
}
}  // namespace

namespace {
// Every (pointer, default) of the job schema's properties, recursively.
void schema_defaults(const json& schema, const std::string& pointer, std::map<std::string, json>& out) {
  const json properties = schema.value("properties", json::object());  // named: items() of a temporary dangles
  for (const auto& [key, sub] : properties.items()) {
    const std::string here = pointer + "/" + key;
    if (sub.contains("default")) out[here] = sub["default"];
    if (sub.value("type", "") == "object") schema_defaults(sub, here, out);
  }
}

// The schema is the source of the defaults; the C++ structs carry them again for C++
// callers (tests, bench). For every test type of the runner's table, this fails, naming the
// field, as soon as a default differs, or a field of the structs has no default in the
// schema, or the schema has one the structs lack.
TEST(SpecDefaults, SchemaDefaultsEqualTheStructDefaultsForEveryField) {
  std::map<std::string, json> all;
  const json schema = json::parse(io::job_schema_text());
  schema_defaults(schema, "", all);
  const json tests = schema["properties"]["test"]["enum"];
  ASSERT_EQ(io::test_types().size(), tests.size());
  for (const auto& type : io::test_types()) {
    const std::string test(type.name);
    SCOPED_TRACE(test);
    const json structs = type.default_spec();
    ASSERT_EQ(structs.at("test"), test);
    // This test's defaults: the core and its own block, not the other tests' blocks.
    std::map<std::string, json> defaults;
    for (const auto& [pointer, value] : all) {
      const std::string top = pointer.substr(1, pointer.find('/', 1) - 1);
      if (top == test || std::find(tests.begin(), tests.end(), top) == tests.end()) defaults[pointer] = value;
    }
    // Service-level fields, read by the coordinator and not by a scene (a scene spec is one
    // replica): `replicas`, and the adaptive replica count (docs/SERVICE.md, Adaptive replica
    // count). They have schema defaults but deliberately no scene struct field.
    const std::set<std::string> job_level = {"/replicas", "/adaptive/min_replicas"};
    for (const auto& [pointer, value] : defaults) {
      SCOPED_TRACE(pointer);
      if (job_level.count(pointer)) continue;
      ASSERT_TRUE(structs.contains(json::json_pointer(pointer))) << "schema default without a struct field";
      EXPECT_EQ(structs.at(json::json_pointer(pointer)), value);
    }
    // The other way: every struct field (but those without a default) has a schema default.
    const std::set<std::string> no_default = {"/test", "/bond_state", "/diameter"};
    const json flat = structs.flatten();
    for (const auto& [pointer, value] : flat.items()) {
      SCOPED_TRACE(pointer);
      if (no_default.count(pointer)) continue;
      EXPECT_TRUE(defaults.count(pointer)) << "struct field without a schema default";
    }
  }
}

TEST(TestTypes, EveryTestOfTheSchemaHasARunnerAndNoOther) {
  const json tests = json::parse(io::job_schema_text())["properties"]["test"]["enum"];
  for (const auto& t : tests) EXPECT_NE(io::find_test_type(t.get<std::string>()), nullptr) << t;
  for (const auto& type : io::test_types())
    EXPECT_NE(std::find(tests.begin(), tests.end(), std::string(type.name)), tests.end()) << type.name;
  EXPECT_EQ(io::find_test_type("no_such_test"), nullptr);
}

TEST(SpecDefaults, TheDefaultPresetIsTheStructDefaults) {
  scene::Numerics n;
  n.dt_safety = -1;  // reset by the preset
  scene::apply_preset(n, "default");
  EXPECT_EQ(io::numerics_to_json(n), io::numerics_to_json(scene::Numerics{}));
  scene::CrushNumerics c;
  c.loading_rate = -1;
  scene::apply_crush_preset(c, "default");
  EXPECT_EQ(io::crush_numerics_to_json(c), io::crush_numerics_to_json(scene::CrushNumerics{}));
}

TEST(SpecDefaults, ParsingUsesTheSchemaNotTheStructs) {
  // Every field of the layered spec is present before it is parsed, so a struct default is
  // never the one that counts.
  const json layered = io::layered_core_spec(base());
  for (const char* p : {"/particles", "/seed", "/material/E", "/material/platen_friction", "/sample/packing_particles",
                        "/numerics/dt_safety", "/numerics/max_overlap", "/crush/strain_max",
                        "/crush/numerics/loading_rate", "/crush/numerics/imbalance_max"})
    EXPECT_TRUE(layered.contains(json::json_pointer(p))) << p;
  // A preset lays only its departures from the default preset, and explicit fields win.
  json j = base();
  j["numerics"] = {{"preset", "reference"}, {"skin", 0.2}};
  j["crush"] = {{"numerics", {{"adaptive_boost", 2.0}}}};
  const scene::CrushSpec s = io::parse_crush_spec(j);
  scene::Numerics ref;
  scene::apply_preset(ref, "reference");
  scene::CrushNumerics ref_crush;
  scene::apply_crush_preset(ref_crush, "reference");
  EXPECT_EQ(s.numerics.dt_safety, ref.dt_safety);
  EXPECT_EQ(s.numerics.skin, 0.2);
  EXPECT_EQ(s.crush.numerics.loading_rate, ref_crush.loading_rate);
  EXPECT_EQ(s.crush.numerics.adaptive_boost, 2.0);
  EXPECT_EQ(s.numerics.preset, "reference");
}
}  // namespace

namespace {
json compact_base() { return {{"test", "compact"}, {"bond_state", "agglomerate"}, {"diameter", 1e-7}}; }

// The compact block: the schema's defaults (docs/COMPACTION.md lists them), the preset's
// share of the block (apply_compact_preset), explicit fields over both, and the crush
// parser refusing a compact spec (and the other way round).
TEST(SpecParse, CompactBlockDefaultsPresetAndExplicitFields) {
  const scene::CompactSpec d = io::parse_compact_spec(compact_base());
  EXPECT_EQ(d.compact.samples, 100);
  EXPECT_DOUBLE_EQ(d.compact.packing_density, 0.33);
  EXPECT_DOUBLE_EQ(d.compact.final_density, 0.6);
  EXPECT_DOUBLE_EQ(d.compact.final_pressure, 0.0);
  EXPECT_DOUBLE_EQ(d.compact.numerics.inertial_number, 2e-3);
  EXPECT_EQ(d.compact.numerics.subcells, 4);

  json j = compact_base();
  j["numerics"] = {{"preset", "fast"}};
  j["compact"] = {{"samples", 8}, {"numerics", {{"pack_rate", 1e-3}}}};
  const scene::CompactSpec s = io::parse_compact_spec(j);
  EXPECT_EQ(s.compact.samples, 8);
  EXPECT_DOUBLE_EQ(s.compact.numerics.inertial_number, 4e-3);  // fast: twice the default
  EXPECT_DOUBLE_EQ(s.compact.numerics.pack_rate, 1e-3);        // the spec's own value wins over fast's 4e-4
  EXPECT_EQ(io::compact_spec_to_json(s)["compact"]["numerics"]["inertial_number"], 4e-3);

  EXPECT_THROW(io::parse_crush_spec(j), io::SpecError);
  EXPECT_THROW(io::parse_compact_spec(base()), io::SpecError);
}

// A knob of compact.numerics put under the shared numerics is said to have moved to the
// compact block, not to the crush one.
TEST(SpecParse, CompactLoadingKnobsUnderNumericsAreRefusedWithTheirNewPlace) {
  json j = compact_base();
  j["numerics"] = {{"pack_rate", 1e-3}};
  try {
    io::check_job_spec(j);
    FAIL() << "accepted numerics.pack_rate";
  } catch (const io::SpecError& e) {
    EXPECT_EQ(std::string(e.what()),
              "/numerics/pack_rate: moved to /compact/numerics/pack_rate (numerics holds only the knobs every test "
              "type shares)");
  }
  j["numerics"] = {{"inertial_number", 1e-3}};
  EXPECT_THROW(io::check_job_spec(j), io::SpecError);
}

TEST(SpecDefaults, TheDefaultCompactPresetIsTheStructDefaults) {
  scene::CompactNumerics c;
  c.inertial_number = -1;  // reset by the preset
  scene::apply_compact_preset(c, "default");
  EXPECT_EQ(io::compact_numerics_to_json(c), io::compact_numerics_to_json(scene::CompactNumerics{}));
  EXPECT_THROW(scene::apply_compact_preset(c, "turbo"), std::invalid_argument);
}

// The checkpoint interval is not physics (docs/SERVICE.md, Checkpoints): the spec hash a
// checkpoint carries does not depend on it, so a job whose interval changed (or a worker
// default used instead) resumes its checkpoints; seed and material still change it.
TEST(SpecHash, IgnoresTheCheckpointIntervalNotThePhysics) {
  for (const char* test : {"crush", "compact"}) {
    SCOPED_TRACE(test);
    json spec = {{"test", test}, {"bond_state", "agglomerate"}, {"diameter", 1e-7}, {"particles", 100},
                 {"sample", {{"packing_particles", 4000}}}};
    const auto hash = io::spec_hash(spec);
    json with = spec;
    with["checkpoint_every_seconds"] = 0.4;
    io::check_job_spec(with);  // a valid field
    EXPECT_EQ(io::spec_hash(with), hash);
    with["checkpoint_every_seconds"] = 3600;
    EXPECT_EQ(io::spec_hash(with), hash);
    with["seed"] = 2;
    EXPECT_NE(io::spec_hash(with), hash);
    json other = spec;
    other["material"] = {{"gamma", 0.5}};
    EXPECT_NE(io::spec_hash(other), hash);
  }
}
}  // namespace
