#pragma once
// Plain C++ description of one crushing replica (no JSON here: common/io parses JSON into
// this struct, filling defaults from ../shared/MODEL.md, Table 1).
#include <cstdint>
#include <string>
#include <vector>

namespace powdem::scene {

enum class BondState { Agglomerate, Aggregate };

struct Material {
  double E = 200e9;          // Young's modulus, Pa
  double nu = 0.3;           // Poisson's ratio
  double gamma = 1.0;        // surface energy, J/m^2 (work of adhesion w = 2 gamma)
  double mu = 0.5;           // Coulomb friction coefficient (on the repulsive part, Eq. 3)
  double sigma_b = 2e9;      // fracture stress of a solid bridge, Pa
  double bond_radius = 0.3;  // a* = a_b / (2 R*)
  double density = 6000.0;   // kg/m^3 before mass scaling
  double f_N = 1.4;          // bond stiffness function f_N(a*, psi) at a* = 0.3 (Eq. 4)
  double f_T = 1.1;          // bond stiffness function f_T(a*) at a* = 0.3 (Eq. 5)
  bool platen_adhesion = true;  // DMT adhesion between particles and platens
  bool platen_friction = true;  // Mindlin friction between particles and platens
};

struct Numerics {
  std::string preset = "default";  // "default" | "fast" | "reference"
  // Time step = dt_safety * sqrt(m_min / k_max) (critical step of the stiffest contact).
  // 0.3: strengths within the chaotic replica floor of the reference (docs/NUMERICS.md);
  // 0.4 trips the overlap guard of 10 nm agglomerates within 30 steps.
  double dt_safety = 0.3;
  // Factor on all masses and inertias. In the dimensionless loading_rate below it changes
  // only the physical time, not the number of steps (see docs/NUMERICS.md).
  double mass_scaling = 1.0;
  // Axial strain rate times the contact time t_c = sqrt(m_min/k_max): the quasi-static
  // knob. Steps to strain e = e / (loading_rate * dt_safety) (25000 to 0.15 by default).
  double loading_rate = 2e-5;
  // > 0: load at this inertial number instead, rate = I / (d sqrt(rho_scaled / sigma_R)),
  // sigma_R the Rumpf estimate of the sample (Eq. 11; bridges for aggregates). Replaces
  // loading_rate; without a Rumpf estimate (no adhesion, no bridges) loading_rate is used.
  double inertial_number = 0.0;
  // Adaptive loading: the rate may rise up to loading_rate * adaptive_boost while the
  // kinetic/elastic energy ratio stays below energy_ratio_target (1 = constant speed).
  double adaptive_boost = 1.0;
  double energy_ratio_target = 1e-3;
  double skin = 0.1;               // Verlet skin, in mean diameters
  double damping = 0.05;           // normal contact damping ratio (viscous, relative velocity)
  bool rotations = true;           // integrate rotations (off only for mu = 0 studies)
  bool stop_at_strength = false;   // stop once the strength is certain (strength-only jobs)
  int curve_points = 500;          // points on the stress-strain curve
  // Guard against a numerical blow-up: an overlap / min radius above this stops the run.
  // Not a validity limit of Hertz: 10 nm agglomerates reach 0.34 at the pole contact by
  // strain 0.12 (a physical indentation; result.json reports max_overlap).
  double max_overlap = 0.5;
  // Quasi-static check: the interval-averaged net platen force relative to the load,
  // |F_top + F_bottom| / (F_top - F_bottom), averaged from strain 0.01 up to the strength
  // (where the stress is at least 0.1 of it). Above imbalance_max the run is flagged not
  // quasi-static. Measured (docs/CRUSHING.md): strengths agree with 4x slower loading up
  // to a mean imbalance of ~0.12 and are biased by inertia from ~0.15 (1 um agglomerates).
  double imbalance_max = 0.15;
};

struct SampleSpec {
  int packing_particles = 20000;   // size of the periodic random packing the sample is cut from
  std::string cache_dir;           // packing cache folder ("" = $POWDEM_CACHE or ~/.cache/powdem)
  std::string sample_file;         // optional: crush these particles (x y z r text, metres)
};

struct CrushSpec {
  std::string name;
  BondState bond_state = BondState::Agglomerate;
  double diameter = 100e-9;        // mean primary particle diameter 2R, m
  int particles = 500;             // particles per sample
  std::uint64_t seed = 1;          // replica seed (derived from the job seed and index)
  Material material;
  double strain_max = 0.2;         // final axial strain
  std::vector<double> snapshot_strains;  // strains at which to write VTK/PNG snapshots
  Numerics numerics;
  SampleSpec sample;
};

}  // namespace powdem::scene

namespace powdem::scene {
// Named numerics presets (values chosen from the speed-against-error study, docs/NUMERICS.md).
// Throws std::invalid_argument for an unknown name. Fields the user set explicitly are
// applied after the preset by the spec parser.
void apply_preset(Numerics& numerics, const std::string& name);
}  // namespace powdem::scene
