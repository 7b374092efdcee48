#pragma once
// JSON job specs: the only place that turns JSON into a scene spec (ARCHITECTURE.md, rule 7).
// The contract is schemas/job.schema.json, embedded at build time so installed binaries
// need no path; valijson decides validity, and errors name the JSON pointer and the rule.
#include <string>
#include <string_view>
#include <nlohmann/json.hpp>
#include "powdem/io/replica.hpp"  // SpecError
#include "powdem/scene/crush_spec.hpp"

namespace powdem::io {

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
// preset is filled; its values are applied by parse_crush_spec on the worker. Needs no
// engine: this is what the coordinator stores.
nlohmann::json validate_job_spec(const nlohmann::json& spec);

// Validates and parses: defaults filled, numerics preset applied first, then the
// numerics fields given explicitly. "seed" is taken as the replica's own seed.
scene::CrushSpec parse_crush_spec(const nlohmann::json& spec);

// The spec with its defaults filled (no "replicas": a CrushSpec is one replica).
nlohmann::json crush_spec_to_json(const scene::CrushSpec& spec);

// Errors of a replica result against schemas/result.schema.json ("" when valid).
std::string check_result(const nlohmann::json& result);

}  // namespace powdem::io
