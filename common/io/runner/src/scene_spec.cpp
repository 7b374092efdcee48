// JSON job spec <-> scene::SpecCore and scene::CrushSpec. The schema's defaults are filled by
// io::with_all_defaults; the preset's departures from the default preset come next; the
// spec's own fields win. Every field is then read with at(): a field without a schema
// default would throw here rather than silently take a C++ default.
#include <stdexcept>
#include "powdem/io/scene_spec.hpp"

namespace powdem::io {
namespace {

using nlohmann::json;

template <class T>
void take(const json& object, const char* key, T& field) {
  field = object.at(key).get<T>();
}

scene::Material parse_material(const json& m) {
  scene::Material out;
  take(m, "E", out.E);
  take(m, "nu", out.nu);
  take(m, "gamma", out.gamma);
  take(m, "mu", out.mu);
  take(m, "sigma_b", out.sigma_b);
  take(m, "bond_radius", out.bond_radius);
  take(m, "density", out.density);
  take(m, "f_N", out.f_N);
  take(m, "f_T", out.f_T);
  take(m, "platen_adhesion", out.platen_adhesion);
  take(m, "platen_friction", out.platen_friction);
  return out;
}

scene::Numerics parse_numerics(const json& n) {
  scene::Numerics out;
  take(n, "preset", out.preset);
  take(n, "dt_safety", out.dt_safety);
  take(n, "mass_scaling", out.mass_scaling);
  take(n, "skin", out.skin);
  take(n, "damping", out.damping);
  take(n, "rotations", out.rotations);
  take(n, "curve_points", out.curve_points);
  take(n, "max_overlap", out.max_overlap);
  return out;
}

scene::CrushNumerics parse_crush_numerics(const json& n) {
  scene::CrushNumerics out;
  take(n, "loading_rate", out.loading_rate);
  take(n, "inertial_number", out.inertial_number);
  take(n, "adaptive_boost", out.adaptive_boost);
  take(n, "energy_ratio_target", out.energy_ratio_target);
  take(n, "stop_at_strength", out.stop_at_strength);
  take(n, "imbalance_max", out.imbalance_max);
  return out;
}

// A named preset's values for a block (throws SpecError naming /numerics/preset).
template <class Numerics, class Apply>
Numerics preset_values(const std::string& name, Apply apply) {
  Numerics n;
  try {
    apply(n, name);
  } catch (const std::invalid_argument& e) {
    throw SpecError("/numerics/preset: " + std::string(e.what()));
  }
  return n;
}

}  // namespace

nlohmann::json numerics_to_json(const scene::Numerics& n) {
  return {{"preset", n.preset},       {"dt_safety", n.dt_safety}, {"mass_scaling", n.mass_scaling},
          {"skin", n.skin},           {"damping", n.damping},     {"rotations", n.rotations},
          {"curve_points", n.curve_points}, {"max_overlap", n.max_overlap}};
}

nlohmann::json crush_numerics_to_json(const scene::CrushNumerics& c) {
  return {{"loading_rate", c.loading_rate},       {"inertial_number", c.inertial_number},
          {"adaptive_boost", c.adaptive_boost},   {"energy_ratio_target", c.energy_ratio_target},
          {"stop_at_strength", c.stop_at_strength}, {"imbalance_max", c.imbalance_max}};
}

void layer_preset(nlohmann::json& layered, const nlohmann::json& given, const std::string& pointer,
                  const nlohmann::json& chosen, const nlohmann::json& base) {
  const json::json_pointer at(pointer);
  for (const auto& [key, value] : chosen.items()) {
    if (key == "preset" || value == base.value(key, json())) continue;
    if (given.contains(at / key)) continue;  // the spec's own value wins
    layered[at / key] = value;
  }
}

nlohmann::json layered_core_spec(const nlohmann::json& spec) {
  json layered = with_all_defaults(spec);  // checks the spec
  const std::string preset = layered.at("numerics").at("preset").get<std::string>();
  layer_preset(layered, spec, "/numerics", numerics_to_json(preset_values<scene::Numerics>(preset, scene::apply_preset)),
               numerics_to_json(preset_values<scene::Numerics>("default", scene::apply_preset)));
  return layered;
}

void parse_spec_core(const nlohmann::json& j, scene::SpecCore& out) {
  out.name = j.value("name", std::string());
  out.bond_state = j.at("bond_state").get<std::string>() == "aggregate" ? scene::BondState::Aggregate
                                                                       : scene::BondState::Agglomerate;
  take(j, "diameter", out.diameter);
  take(j, "particles", out.particles);
  take(j, "seed", out.seed);
  out.material = parse_material(j.at("material"));
  const json& sample = j.at("sample");
  take(sample, "packing_particles", out.sample.packing_particles);
  out.sample.sample_file = sample.value("sample_file", std::string());
  out.numerics = parse_numerics(j.at("numerics"));
}

nlohmann::json spec_core_to_json(const scene::SpecCore& s) {
  const auto& m = s.material;
  json out = {
      {"bond_state", s.bond_state == scene::BondState::Aggregate ? "aggregate" : "agglomerate"},
      {"diameter", s.diameter},
      {"particles", s.particles},
      {"seed", s.seed},
      {"material",
       {{"E", m.E}, {"nu", m.nu}, {"gamma", m.gamma}, {"mu", m.mu}, {"sigma_b", m.sigma_b},
        {"bond_radius", m.bond_radius}, {"density", m.density}, {"f_N", m.f_N}, {"f_T", m.f_T},
        {"platen_adhesion", m.platen_adhesion}, {"platen_friction", m.platen_friction}}},
      {"sample", {{"packing_particles", s.sample.packing_particles}}},
      {"numerics", numerics_to_json(s.numerics)},
  };
  if (!s.name.empty()) out["name"] = s.name;
  if (!s.sample.sample_file.empty()) out["sample"]["sample_file"] = s.sample.sample_file;
  return out;
}

scene::CrushSpec parse_crush_spec(const nlohmann::json& spec) {
  json layered = layered_core_spec(spec);
  if (layered.at("test") != "crush") throw SpecError("/test: a crush spec needs test \"crush\", got " + layered["test"].dump());
  const std::string preset = layered.at("numerics").at("preset").get<std::string>();
  layer_preset(layered, spec, "/crush/numerics",
               crush_numerics_to_json(preset_values<scene::CrushNumerics>(preset, scene::apply_crush_preset)),
               crush_numerics_to_json(preset_values<scene::CrushNumerics>("default", scene::apply_crush_preset)));
  scene::CrushSpec out;
  parse_spec_core(layered, out);
  const json& crush = layered.at("crush");
  take(crush, "strain_max", out.crush.strain_max);
  take(crush, "snapshot_strains", out.crush.snapshot_strains);
  out.crush.numerics = parse_crush_numerics(crush.at("numerics"));
  return out;
}

nlohmann::json crush_spec_to_json(const scene::CrushSpec& s) {
  json out = spec_core_to_json(s);
  out["test"] = "crush";
  out["crush"] = {{"strain_max", s.crush.strain_max},
                  {"snapshot_strains", s.crush.snapshot_strains},
                  {"numerics", crush_numerics_to_json(s.crush.numerics)}};
  return out;
}

}  // namespace powdem::io
