#pragma once
// The engine: particles, box, neighbour list, contact history, platens and the velocity
// Verlet integrator. It reports through return values and observers; no I/O.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>
#include "powdem/dem/contact_laws.hpp"
#include "powdem/dem/domain.hpp"
#include "powdem/dem/particles.hpp"

namespace powdem::dem {

// The physics a scene switches on. Each combination is a separate compiled kernel, so a
// scene without bonds or friction carries no cost for them in its inner loop.
struct Physics {
  bool adhesion = true;   // DMT pull-off (Eq. 1)
  bool friction = true;   // Hertz-Mindlin tangential spring with the Coulomb limit (Eq. 3)
  bool bonds = false;     // solid bridges (Eq. 4-8)
  bool rotation = true;   // integrate angular velocities
};

struct Material {
  double E = 200e9, nu = 0.3;
  double w = 2.0;              // work of adhesion 2 gamma, J/m^2
  double mu = 0.5;
  double sigma_b = 2e9, a_star = 0.3, f_N = 1.4, f_T = 1.1;
  double damping = 0.0;        // contact damping ratio beta (0 = none)
  bool platen_adhesion = true;
  bool platen_friction = true;
};

// A rigid flat platen: the half-space behind `point` opposite to `normal` (normal points
// into the sample). It moves at a prescribed velocity and reports the force it receives.
struct Platen {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();
  Vec3 velocity = Vec3::Zero();
  Vec3 force = Vec3::Zero();   // total force received from the particles (last step)
  int contacts = 0;            // particles touching it (last step)
};

enum class PlatenContact { Excluded, Included };

struct BreakEvent {
  std::uint32_t a, b;          // particle ids, a < b
  long long step;
  BreakMode mode;
  Vec3 position;               // bridge centre at break
};

struct Guards {
  double max_overlap = 0.25;   // overlap / smaller radius beyond which the run stops
  bool check_domain = true;    // open axes: a particle outside Domain [lo, hi] stops the run
  // Open axes: a particle that leaves the Domain with a finite state slower than
  // escape_speed_limit x its (mass-scaled) elastic wave speed sqrt(E / rho) is frozen
  // (velocity zero, infinite mass: out of the dynamics, kept in place, reported by
  // escaped()) instead of stopping the run. Faster, it is a numerical blow-up.
  bool freeze_escaped = false;
  double escape_speed_limit = 0.05;
};

struct Energies {
  double kinetic = 0.0;        // translational + rotational
  double elastic = 0.0;        // Hertz + bridge + tangential springs
};

struct PairView {              // a pair in contact or bonded, for observers
  std::uint32_t a, b;
  BridgeState state;
  bool touching;               // in contact now (intact bonds always count)
};

// How many threads a step uses: up to omp_get_max_threads(). With `adaptive` (the
// default) a step may run with fewer when the engine measures that to be faster, e.g. on a
// host where another process keeps a core busy. Results are bitwise identical for every
// thread count, so this changes only the speed.
struct ThreadPolicy {
  bool adaptive = true;
};
// The policy of Systems constructed afterwards (process-wide default).
void set_default_thread_policy(const ThreadPolicy& policy);

// The instruction set of the force kernel (the pair walk, 85 % of a step): the baseline
// x86-64 one (SSE2, two contacts per vector instruction) or AVX2 (four), chosen at run time
// from the CPU, so one portable build runs the faster code where the CPU has it. Both give
// bitwise the same results (docs/MODEL.md, Determinism). The environment variable
// POWDEM_ISA=generic|avx2 overrides the choice (read at the first force pass).
enum class KernelIsa { Generic, Avx2 };
// The instruction set force passes use now (throws std::invalid_argument on a bad
// POWDEM_ISA: an unknown name, or avx2 on a CPU without it).
KernelIsa kernel_isa();
const char* kernel_isa_name(KernelIsa isa);   // "generic", "avx2"
bool kernel_isa_supported(KernelIsa isa);     // compiled in and the CPU has it
// The instruction set of that name (as POWDEM_ISA spells it); throws std::invalid_argument,
// naming `what` (e.g. "POWDEM_ISA=x"), for an unknown name or one this CPU or build lacks.
KernelIsa kernel_isa_named(const std::string& name, const std::string& what);
// Process-wide, for all Systems (tests and benchmarks compare the two); throws
// std::invalid_argument if not supported.
void set_kernel_isa(KernelIsa isa);

// The phases of a force pass, per thread, for speed diagnostics (System::phase_times):
// fork (from the pass's start until the thread runs), first kick and drift (with the ghost
// copies a range writes for the others), barrier (waiting for the other threads' kicks, or
// in a step that cannot rebuild for the later ranges' ghosts only), rebuild (neighbour
// rebuilds and repartitions, with their barriers: in the few steps that have them), walk of
// the pairs (with the copy of the ghosts it reads), the particles that receive no boundary
// contribution (platens, second kick, guards), wait for the earlier ranges' walks, the
// receiving particles, join (from the thread's end until the pass's region ends).
enum class PassPhase { Fork, Kick, Barrier, Rebuild, Walk, Particles, WaitWalks, Receivers, Join };
inline constexpr int kPassPhases = 9;
const char* pass_phase_name(PassPhase phase);  // "fork", "kick", ...
struct PhaseTimes {
  long long passes = 0;                                   // force passes timed
  std::vector<std::array<double, kPassPhases>> seconds;   // per thread: summed wall time
};

class System {
 public:
  System(Particles particles, Domain domain, Material material, Physics physics, double skin,
         Guards guards = {});
  ~System();
  System(System&&) noexcept;
  System& operator=(System&&) noexcept;

  // t_c = sqrt(m_min / k_max): the contact time of the stiffest contact the physics allows
  // (Hertz at overlap h_ref_over_R * R, bridges, tangential and rotational coupling), with
  // the platen contact (stiffer: one deformable body, R* = R) if `platens` says so. The time
  // step is a safety factor times this, never a magic constant. The platen contact is an
  // explicit argument, not read from whether platens were added yet, so the result does not
  // depend on the order of set-up calls: scenes with platens (crushing) pass Included;
  // packing and sample preparation (no platens) pass Excluded (including it there would
  // change their time step).
  double contact_time(PlatenContact platens, double h_ref_over_R = 0.05) const;
  void set_time_step(double dt);
  double time_step() const;

  int add_platen(const Platen& p);
  const std::vector<Platen>& platens() const;
  void set_platen_velocity(int platen, const Vec3& velocity);  // prescribed from the next step on

  // A stress-free intact bridge on every pair whose gap is below gap_tol (m). Returns the
  // number of bonds formed.
  std::size_t bond_touching_pairs(double gap_tol);

  // Forces and torques at the current state without advancing positions; incremental
  // histories (tangential springs, bridge rotations) advance by the current relative
  // velocities times the time step, so prescribed kinematics can drive the contacts.
  void evaluate();
  void step();
  // Steps, calling after_each() after each one, until it returns false; returns the steps
  // taken. The same trajectory as step() in a loop, bit for bit, but the steps share one
  // OpenMP region (forces.cpp): the other threads wait at a barrier while after_each runs on
  // the calling thread, which saves the region's fork and join each step (~3 % of a
  // two-thread step on 5000 particles, docs/BENCHMARKS.md). after_each may read anything and
  // call any setter (a change the region cannot follow, e.g. a neighbour build a setter
  // asks for, a new thread count or platen count, ends the region and the next step starts
  // a new one), but must not call
  // step(), run(), run_while() or evaluate() (std::logic_error). Its exceptions, and the
  // engine's (NumericalError), reach the caller; the step they end is counted in
  // step_count().
  long long run_while(const std::function<bool()>& after_each);
  void run(long long steps);  // run_while for `steps` steps

  // Read-only: the engine keeps derived state per particle (inverse masses, the positions
  // at the last neighbour build, frozen flags), so changes go through the setters below.
  const Particles& particles() const;
  // Prescribed kinematics (tests, driven scenes). A frozen particle (escaped()) cannot be
  // set in motion again. A position moved by more than half the skin since the last
  // neighbour build makes the next evaluate() or step() rebuild the list.
  void set_position(std::size_t i, const Vec3& x);
  void set_velocity(std::size_t i, const Vec3& v);
  void set_angular_velocity(std::size_t i, const Vec3& w);
  const Domain& domain() const;
  const Physics& physics() const;
  const Material& material() const;
  void set_material(const Material& m);   // e.g. switch friction on after packing
  Guards& guards();
  void set_thread_policy(const ThreadPolicy& policy);
  int threads_last_step() const;   // threads the last step() ran with

  // Periodic cells: change the lengths, mapping positions affinely about the lower corner
  // (imposed homogeneous strain). With a strain rate set (below), the positions at the
  // last neighbour build are mapped with them, so the rebuild check sees the displacements
  // relative to the cell's affine motion and adds the strain since the build separately
  // (fewer rebuilds); without, the check compares raw displacements (conservative, and
  // packing results stay bit for bit those of earlier versions).
  void set_box(const Vec3& lo, const Vec3& hi);
  // Homogeneous deformation rate of the periodic cell, diagonal (1/s), used from the next
  // force evaluation until changed; default zero. The particle velocities are then the
  // velocities relative to the cell's affine field u(x) = rate .* x (set_box maps the
  // positions, the drift adds v dt), so the pair kernel adds the affine part to the
  // relative velocity of each pair: v_rel = v_i - v_j - rate .* r_ij, with r_ij the
  // minimum-image vector from i to j (normal damping, Mindlin increment, bridge shear). A
  // pair that keeps its shape while the cell strains around it then sees no relative
  // velocity. Only periodic axes may strain (std::invalid_argument otherwise).
  void set_strain_rate(const Vec3& rate);
  const Vec3& strain_rate() const;

  long long step_count() const;
  double time() const;
  Energies energies() const;
  // Virial (contact) stress of the pair forces, compression positive:
  // sigma = -(1/V) sum over pairs of r_ij (x) f_i, with r_ij from i to j. Throws
  // std::logic_error if the last force pass did not record the pair forces.
  Eigen::Matrix3d virial_stress(double volume) const;
  // Whether force passes store each touching pair's force for virial_stress() (default on).
  // A scene that never asks for the virial (crushing) turns it off and saves a 24-byte
  // store per contact and step (3.5 % of a step, docs/BENCHMARKS.md). Turned on again, the
  // forces are there after the next force pass. No effect on the trajectory.
  void set_record_pair_forces(bool on);
  // Speed diagnostics (powdem-bench --phase-times): time each phase of each force pass per
  // thread (one clock read per phase boundary and thread; off by default). Turning it on
  // resets the sums. No effect on the trajectory.
  void set_phase_timing(bool on);
  PhaseTimes phase_times() const;
  std::vector<int> coordination() const;          // contacts (touching or bonded) per particle
  std::vector<PairView> interacting_pairs() const;
  const std::vector<BreakEvent>& break_log() const;
  std::size_t pair_count() const;                 // pairs in the Verlet list
  long long rebuild_count() const;
  double max_overlap_ratio() const;               // largest overlap / smaller radius (last step)
  // Particles frozen after leaving the domain (Guards::freeze_escaped), in the order they
  // left (ties by index).
  const std::vector<std::uint32_t>& escaped() const;

  // Checkpoints (checkpoint.cpp; docs/FORMATS.md, "Checkpoints"). save_state() returns the
  // whole state a run needs to continue exactly: particles (positions, velocities, angular
  // velocities, forces and torques of the last step), the pair list in its order with the
  // contact histories and bridge states, the positions at the last neighbour build, the
  // cell and its strain rate, platens and their contact histories, step count, time, time
  // step, material, guards, break log and escaped particles. Between steps it does not change
  // the trajectory (nothing is rebuilt or reordered). restore_state() puts such bytes back
  // into a System built the same way (same particles, radii, masses, physics, periodic axes,
  // skin and number of platens), after which step() continues bit for bit as the saved
  // System would have, for any thread count. Throws CheckpointError (bytes.hpp) naming what
  // does not match, or for truncated, corrupt or other-version bytes; the System is then
  // unchanged.
  std::vector<std::uint8_t> save_state() const;
  void restore_state(std::span<const std::uint8_t> bytes);

  struct Impl;
 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace powdem::dem
