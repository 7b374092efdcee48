#pragma once
// Private state of System, shared by the engine's translation units.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <functional>
#include <utility>
#include <vector>
#include <omp.h>
#include "pair_history.hpp"
#include "pass_results.hpp"
#include "threads.hpp"
#include "work_shares.hpp"
#include "powdem/dem/contact_model.hpp"
#include "powdem/dem/system.hpp"

namespace powdem::dem {

// The threads the engine's parallel regions can get: inside an active parallel region that
// cannot nest further (a scene's loop over independent samples, compact_cell.cpp) they run
// on one thread, whatever omp_get_max_threads() says, and a pass must not wait at its
// barriers for threads that never come (it did: `powdem sim --threads 2` of a compaction
// hung in the samples' preparation).
inline int engine_threads() {
  if (omp_get_active_level() >= omp_get_max_active_levels()) return 1;
  return omp_get_max_threads();
}

// The Verlet pair list, sorted by (i, j) with i < j, and what is computed per pair. Its
// history (what outlives a step) is PairHistory, aligned with it.
struct PairList {
  std::vector<std::uint32_t> i, j;
  // Constants recomputed at each build: R*, 1/R*, reduced mass m*, and for bridges their
  // damping coefficient 2 beta sqrt(m* k_N) (saves divisions and a square root per pair
  // and step).
  std::vector<double> R_star, inv_R_star, m_star, bridge_damping;
  // Result of the last force pass: force on i (on j: minus it). Valid only where
  // `touching` is set: other slots are stale.
  std::vector<Vec3> force_on_i;
  std::vector<std::uint8_t> touching;  // in contact (or bonded) at the last step

  std::size_t size() const { return i.size(); }
  std::uint64_t key(std::size_t k) const { return (std::uint64_t(i[k]) << 32) | j[k]; }
};

// How the force pass shares the work among threads (forces.cpp): thread t owns the
// particles [particle_begin[t], particle_begin[t + 1]) and the pairs whose i is one of them,
// [pair_begin[t], pair_begin[t + 1]). Boundary pairs (is_boundary: j beyond the owner's
// range) leave j's share in their slot: the boundary pairs particle q is j of are its
// entries [in_start[q], in_start[q + 1]), in descending pair order, and entry e's slot is
// received_F[in_slot[e]] (and received_T). The slots are grouped by the range that writes
// them (writer t: [slot_begin[t], slot_begin[t + 1])), in the readers' order within a
// group, so that a reader reads them nearly in a row (in a row with two threads). A writer
// fills its group in its own buffer first (slot_buffer[t], at slot[k] from the group's
// start), then streams it into received_F/T at the end of its walk, before its done flag:
// lines written in place would each wait for the reader's core to give them back, which
// cost two threads ~24 us of a ~200 us step (docs/BENCHMARKS.md). Rebuilt after each
// neighbour build or thread-count change, and every kMaxAge steps (the step count at which
// it was made: made_at_step) as contacts change the cost balance. Speed only: results do
// not depend on the partition.
struct ThreadPartition {
  int threads = 0;
  bool valid = false;
  std::vector<std::uint32_t> particle_begin;
  std::vector<std::size_t> pair_begin;
  std::vector<std::uint8_t> is_boundary;
  std::vector<std::uint32_t> in_start, in_slot, slot;
  std::vector<std::size_t> slot_begin;
  std::vector<Vec3> received_F, received_T;
  struct SlotBuffer {
    std::vector<Vec3> F, T;
  };
  std::vector<SlotBuffer> slot_buffer;
  // The particles with boundary pairs to receive, per owner t: receivers[receiver_begin[t] ..
  // receiver_begin[t + 1]), ascending.
  std::vector<std::uint32_t> receivers;
  std::vector<std::size_t> receiver_begin;
  // Ghosts: a copy of each receiver's position, velocity and spin (receivers[g] in
  // ghost_x[g], ...), written by its owner after the first kick and read, instead of the
  // particle arrays, by the walks of the boundary pairs (ghost_of[k]: their j's ghost).
  // The walks of other ranges thus read no line of a range's particle arrays, whose owner
  // writes them twice per step: reading them pulled those lines, and the hardware
  // prefetcher their neighbours, into the other core, and the owner then waited to get
  // them back (two threads: ~40 us of a 250 us step; docs/BENCHMARKS.md). The radii are
  // constant: ghost_r is filled when the partition is made.
  std::vector<std::uint32_t> ghost_of;
  std::vector<Vec3> ghost_x, ghost_v, ghost_w;
  std::vector<double> ghost_r;
  // Each reading thread t copies the ghosts of the later ranges (indices from
  // receiver_begin[t + 1] on) into its own arrays before its walk: one sequential read of
  // lines written on another core instead of a miss per pair (+3 %).
  struct GhostCopy {
    std::vector<Vec3> x, v, w;
  };
  std::vector<GhostCopy> ghost_copy;
  long long made_at_step = 0;
  static constexpr long long kMaxAge = 500;
  // Measured speed per thread, for the cut (forces.cpp, partition_threads): each thread's
  // busy seconds in the ordinary steps since the partition was made (its waits at the
  // barrier and for the earlier walks left out; a line of its own per thread), the
  // estimated work of each range, and from them each thread's speed (work units per
  // second, averaged over the partitions made with this thread count; 0: not measured).
  // On a VM whose vCPUs run at different speeds (one 20-33 % slower for minutes, seen on
  // this project's host) equal shares leave the fast thread waiting.
  std::vector<ThreadBusy> busy;  // (work_shares.hpp)
  std::vector<double> work_of, speed;

  // The particles thread tid of `nth` owned in the cut now in place, if it was made for as
  // many threads and n particles (their lines are in that thread's cache), else an equal
  // share by index. Any split gives the same results: a choice of speed only.
  std::pair<std::size_t, std::size_t> last_range(int tid, int nth, std::size_t n) const {
    const auto t = std::size_t(tid), m = std::size_t(nth);
    if (threads == nth && particle_begin.size() == m + 1 && particle_begin[m] == n)
      return {particle_begin[t], particle_begin[t + 1]};
    return {n * t / m, n * (t + 1) / m};
  }
};

// Cell grid of a neighbour build.
struct Grid {
  Vec3 lo = Vec3::Zero();
  std::array<int, 3> n{1, 1, 1};
  Vec3 size = Vec3::Zero();  // cell edge per axis
  int index(const Vec3& x, const std::array<bool, 3>& per) const {
    std::array<int, 3> c{};
    for (int k = 0; k < 3; ++k) {
      int ck = int(std::floor((x[k] - lo[k]) / size[k]));
      if (per[k]) ck = ((ck % n[k]) + n[k]) % n[k];
      c[k] = std::clamp(ck, 0, n[k] - 1);
    }
    return (c[2] * n[1] + c[1]) * n[0] + c[0];
  }
};

// Scratch of a neighbour build, shared by its serial and parallel parts.
struct NeighbourScratch {
  Grid grid;
  std::vector<int> cell_of, start;
  std::vector<std::uint32_t> sorted;
  std::vector<std::vector<std::uint64_t>> local;  // candidate keys per thread chunk
  // The merged list and history under construction, then the previous build's: kept from
  // one build to the next so that a build writes into memory it already has (fresh
  // allocations of a few MB cost a page fault per 4 kB at every build).
  std::vector<std::uint32_t> merged_i, merged_j;
  PairHistory merged_history;
};

// One platen's contacts, per particle: Mindlin history and the last results.
struct PlatenContacts {
  std::vector<Vec3> tangential, force, torque;
  std::vector<std::uint8_t> touching;
};

enum class PassMode { Evaluate, Step };

// The steps of System::run_while, run in one parallel region (forces.cpp, force_pass):
// next() is called between two steps on thread 0 (the caller's thread), the other threads
// waiting. It concludes a step for the thread tuner, runs the caller's after_each, and says
// whether the next step may run in the same region: not if after_each says stop
// (`stopped`), if the neighbour list must be built first, or if the tuner wants another
// thread count, or after_each changed omp_set_num_threads (force_pass also leaves for a
// change of platen count or phase timing; the kernel cannot change: a System's physics and
// periodic axes are fixed).
// run_while then starts the next region as step() would.
struct StepLoop {
  const std::function<bool()>& after_each;
  int max_threads;
  long long steps = 0;
  bool stopped = false;
  double step_start = 0.0;  // (steady clock seconds) the current step's start, for the tuner
  // omp_get_max_threads() before the region, and what after_each set it to (0: unchanged).
  // Inside the region omp_set_num_threads sets thread 0's own copy of the count, which the
  // region's end would drop: run_while sets it again outside, as if after_each had run
  // between two step() calls.
  int omp_max = 0;
  int omp_wanted = 0;
  bool next(System::Impl& s, int threads, bool rebuilt);
};

// Steady-clock seconds: the step times the tuner is given, the phase timer's laps.
inline double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct System::Impl {
  Particles particles;
  Domain domain;
  Material material;
  ContactModel model;               // the laws of `material`, rebuilt whenever it changes
  Physics physics;
  double skin;
  Guards guards;

  double dt = 0.0;
  double history_dt = 0.0;          // time over which incremental histories advance in forces()
  long long step_count = 0;
  double time = 0.0;
  long long rebuilds = 0;
  double max_overlap = 0.0;         // largest overlap / smaller radius of the last force pass
  bool need_build = true;
  bool record_pair_forces = true;   // set_record_pair_forces
  bool pair_forces_current = true;  // pairs.force_on_i holds the last pass's forces
  bool time_phases = false;         // set_phase_timing
  bool in_after_each = false;       // inside run_while's after_each (no step, run or evaluate there)
  PhaseTimes phase_sums;

  std::vector<Platen> platens;
  std::vector<PlatenContacts> platen_contacts;  // aligned with platens

  PairList pairs;
  PairHistory history;
  ThreadPartition partition;
  ThreadTuner tuner;
  int last_threads = 1;

  std::vector<Vec3> x_at_build;          // positions at the last neighbour build, mapped by set_box
  double r_max_at_build = 0.0;           // largest radius at the last build (its cut-off 2 r_max + skin)
  Vec3 scale_since_build = Vec3::Ones(); // cell stretch per periodic axis since the last build
  Vec3 strain_rate = Vec3::Zero();       // the cell's deformation rate (set_strain_rate)
  // Squared displacement (relative to the cell's affine motion) beyond which a particle
  // triggers a rebuild: (skin/2)^2 without cell strain since the build, less with it.
  double rebuild_d2() const;
  // An upper bound of the largest squared drift (as the first kick of the next step will
  // compute it against x_at_build) made at the end of each step's force pass, from the
  // drifts of its kick and the velocities the next kick will give: (sqrt(D) + dt |v'|)^2.
  // While it is below rebuild_d2(), the next step cannot rebuild, so its threads need not
  // meet after the kick (forces.cpp, force_pass). Kept with bonds only: without, a step's
  // threads walk before they know whether it rebuilds, and walk again if it does. Every
  // setter that changes what the next kick computes (positions, velocities, masses, the time
  // step, the cell) clears it (drift_bound_valid), as does any pass that is not a step.
  double drift_bound_d2 = 0.0;
  bool drift_bound_valid = false;
  std::vector<BreakEvent> breaks;
  std::vector<std::uint8_t> frozen;      // left the domain and frozen (Guards::freeze_escaped)
  std::vector<std::uint32_t> escaped;    // the frozen ones, in order

  NeighbourScratch scratch;
  PassScratch pass_scratch;  // (forces.cpp, force_pass)

  // neighbour.cpp: build() = build_begin (serial), build_candidates (per thread chunk),
  // build_end (serial); the parts can run inside a parallel region.
  void build();
  void build_begin(int threads);
  void build_candidates(int tid, int nt);
  void build_end();
  void pair_constants();
  // forces.cpp: one parallel region. Step: first kick and drift, a neighbour rebuild if
  // needed, then (both modes) pair and platen forces, per-particle sums, guards, and for a
  // step the second kick. Returns whether it rebuilt the neighbour list.
  // With a StepLoop (steps only): steps in one region until loop->next() says otherwise.
  bool pass(PassMode mode, int threads, StepLoop* loop = nullptr);
  template <bool Adh, bool Fric, bool Bond, bool Rot, bool Per>
  bool force_pass(PassMode mode, int threads, StepLoop* loop);
  // The cut's estimate of the work (forces.cpp, partition_threads): per particle, its own
  // cost and that of the pairs it is i of, into `work`, and each range's total into
  // part[tid]. In a region each thread estimates the particles it owned until now, whose
  // data is in its cache: done by one thread for all, at a two-thread rebuild or
  // repartition, reading the other half's lines took 178 of the cut's 312 us of serial
  // time with near vCPUs (issue 12 session 21, docs/BENCHMARKS.md).
  struct PartitionWork {
    std::vector<double> work, part;
  } partition_work;
  void prepare_partition_work(int threads);
  void estimate_partition_work(int tid, int threads);
  // estimated: take partition_work (every thread's estimate_partition_work done since
  // prepare_partition_work), else estimate here.
  void partition_threads(int threads, bool estimated = false);
  void finish_particles(std::size_t first_bad, int leaving);  // system.cpp: escapes, guard errors
  // system.cpp: what step() and run_while do before a step that may start a region: the
  // time step checked, the list built and the forces evaluated if needed. Returns the
  // threads the engine may use (engine_threads).
  int prepare_steps();
};

}  // namespace powdem::dem
