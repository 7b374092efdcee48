#pragma once
// JSON job specs and results, checked against their contracts: schemas/job.schema.json and
// schemas/result.schema.json, embedded at build time so installed binaries need no path;
// valijson decides validity, and errors name the JSON pointer and the rule. Engine-free:
// this is all the coordinator and the client need. Turning a spec into the C++ structs of
// a scene is the runner's job (powdem/io/scene_spec.hpp, library powdem_runner).
#include <stdexcept>
#include <string>
#include <string_view>
#include <nlohmann/json.hpp>

namespace powdem::io {

// A spec that cannot be run (bad field, value out of range); what() names the field.
struct SpecError : std::runtime_error { using std::runtime_error::runtime_error; };

// The embedded schema texts (schemas/job.schema.json, schemas/result.schema.json).
std::string_view job_schema_text();
std::string_view result_schema_text();

// Parses JSON text; throws SpecError "ORIGIN: malformed JSON at byte N: ..." on bad syntax.
nlohmann::json parse_json_text(std::string_view text, std::string_view origin);
// Reads and parses a JSON file; SpecError names the file.
nlohmann::json read_json_file(const std::string& path);

// Schema validation plus the cross-field rules a schema cannot say (particles <= the
// packing, snapshot strains <= strain_max). Throws SpecError "/pointer: rule"; needs no
// engine, so a client can check a spec before sending it.
void check_job_spec(const nlohmann::json& spec);

// Validates a job spec and returns it normalised: every default of the schema filled (so
// that stored specs can be queried field by field), except that under "numerics" only the
// preset is filled, and nothing under "crush.numerics": the preset's values are applied
// when the spec is parsed for a run. This is what the coordinator stores.
nlohmann::json validate_job_spec(const nlohmann::json& spec);

// Validates a job spec and returns it with every default of the schema filled, the
// numerics' too (their defaults are the "default" preset). The schema is the one source of
// defaults: the runner parses this, layers the chosen preset's departures from the default
// preset on it, and never falls back on a C++ default (tests/unit/test_spec_parse.cpp
// checks that the structs carry the same values anyway, for C++ callers).
nlohmann::json with_all_defaults(const nlohmann::json& spec);

// Errors of a replica result against schemas/result.schema.json ("" when valid).
std::string check_result(const nlohmann::json& result);

// A replica result without what depends on how and how fast it ran rather than on its spec:
// wall_seconds, particle_steps_per_second, engine, the *_seconds of numerics_used and
// compact.pack_stage.seconds. A resumed run's result equals an uninterrupted one's up to
// these (docs/FORMATS.md, "Checkpoints").
nlohmann::json without_timings(nlohmann::json result);

}  // namespace powdem::io
