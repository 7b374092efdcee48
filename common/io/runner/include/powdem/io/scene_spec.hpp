#pragma once
// JSON job spec <-> the scenes' plain C++ specs (ARCHITECTURE rule 7: parsed in one place).
// Part of the runner (powdem_runner): it needs the scene headers, which the engine-free
// powdem_io does not include.
//
// Defaults come from the schema (io::with_all_defaults); the numerics preset is layered on
// top as the preset's departures from the "default" preset (scene::apply_preset for the
// core numerics, each test type's own preset function for its block's numerics), then the
// fields the spec gives win. Parsing reads every field from that layered spec, never a C++
// default.
#include <string>
#include <nlohmann/json.hpp>
#include "powdem/io/spec.hpp"
#include "powdem/scene/crush_spec.hpp"

namespace powdem::io {

// --- The common core (every test type).
// The spec with every schema default and the core numerics preset layered on (SpecError
// for a bad spec).
nlohmann::json layered_core_spec(const nlohmann::json& spec);
// Sets, at `pointer` (e.g. "/crush/numerics") of `layered`, the fields where the chosen
// preset's block `chosen` departs from the default preset's `base`, unless `given` (the
// spec as written) sets them itself.
void layer_preset(nlohmann::json& layered, const nlohmann::json& given, const std::string& pointer,
                  const nlohmann::json& chosen, const nlohmann::json& base);
// The core fields of a layered spec. "seed" is taken as the replica's own seed.
void parse_spec_core(const nlohmann::json& layered, scene::SpecCore& out);
// The core as JSON (every field; no "test", no test block, no "replicas").
nlohmann::json spec_core_to_json(const scene::SpecCore& core);
nlohmann::json numerics_to_json(const scene::Numerics& numerics);

// --- The crushing test.
scene::CrushSpec parse_crush_spec(const nlohmann::json& spec);
// The spec with its defaults filled (no "replicas": a CrushSpec is one replica).
nlohmann::json crush_spec_to_json(const scene::CrushSpec& spec);
nlohmann::json crush_numerics_to_json(const scene::CrushNumerics& numerics);

}  // namespace powdem::io
