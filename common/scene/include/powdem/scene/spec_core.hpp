#pragma once
// What every test type's spec shares (docs/TEST_TYPES.md): the condition (bond state,
// particle size, sample size, seed), the material, the sample source and the numerics that
// every scene uses (time step, masses, skin, damping, rotations, curve resolution, guard).
// Plain C++ (no JSON here: common/io parses JSON into these structs; defaults of the paper's
// Table 1, docs/MODEL.md; schemas/job.schema.json carries the same defaults and a test
// checks that they agree).
#include <cstdint>
#include <string>

namespace powdem::scene {

// The job's bond state: how the primary particles are held together.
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

// Numerical knobs every scene shares. Each test type adds its own (loading) numerics in its
// block, e.g. CrushNumerics.
struct Numerics {
  std::string preset = "default";  // "default" | "fast" | "reference"
  // Time step = dt_safety * sqrt(m_min / k_max) (critical step of the stiffest contact).
  // 0.3: strengths within the chaotic replica floor of the reference (docs/NUMERICS.md);
  // 0.4 trips the overlap guard of 10 nm agglomerates within 30 steps.
  double dt_safety = 0.3;
  // Factor on all masses and inertias. With a loading rate given per contact time it changes
  // only the physical time, not the number of steps (see docs/NUMERICS.md).
  double mass_scaling = 1.0;
  double skin = 0.1;               // Verlet skin, in mean diameters
  double damping = 0.05;           // normal contact damping ratio (viscous, relative velocity)
  bool rotations = true;           // integrate rotations (off only for mu = 0 studies)
  int curve_points = 500;          // points on the recorded curve
  // Guard against a numerical blow-up: an overlap / min radius above this stops the run.
  // Not a validity limit of Hertz: 10 nm agglomerates reach 0.34 at the pole contact by
  // strain 0.12 (a physical indentation; result.json reports max_overlap).
  double max_overlap = 0.5;
};

struct SampleSpec {
  int packing_particles = 20000;   // size of the periodic random packing the sample is cut from
  std::string cache_dir;           // packing cache folder ("" = $POWDEM_CACHE or ~/.cache/powdem)
  std::string sample_file;         // optional: use these particles (x y z r text, metres)
};

// The common core of every test type's spec (one replica: `seed` is the replica's own).
struct SpecCore {
  std::string name;
  BondState bond_state = BondState::Agglomerate;
  double diameter = 100e-9;        // mean primary particle diameter 2R, m
  int particles = 500;             // particles per sample
  std::uint64_t seed = 1;          // replica seed (derived from the job seed and index)
  Material material;
  Numerics numerics;
  SampleSpec sample;
};

// Named numerics presets (values chosen from the speed-against-error study,
// docs/NUMERICS.md). Resets `numerics` to the preset's values; fields the user set
// explicitly are applied after it by the spec parser. Each test type has its own preset
// function for its block's numerics (e.g. apply_crush_preset), called with the same name.
// Throws std::invalid_argument for an unknown name.
void apply_preset(Numerics& numerics, const std::string& name);

}  // namespace powdem::scene
