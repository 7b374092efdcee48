// Invariances: objectivity of the tangential history, periodic images, thread count,
// instruction set.
#include <cmath>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <omp.h>
#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include "cluster_fixture.hpp"

using namespace powdem;
using powdem::test::Vec3;

namespace {
// Prescribe a rigid motion of the pair: positions c + rot r_k, velocities omega x (x - c),
// spins omega.
void move_rigidly(dem::System& s, const Vec3& c, const Vec3& r0, const Vec3& r1, const Eigen::AngleAxisd& rot,
                  const Vec3& omega) {
  s.set_position(0, c + rot * r0);
  s.set_position(1, c + rot * r1);
  const auto& p = s.particles();
  s.set_velocity(0, omega.cross(p.x[0] - c));
  s.set_velocity(1, omega.cross(p.x[1] - c));
  s.set_angular_velocity(0, omega);
  s.set_angular_velocity(1, omega);
}

// Rotate a bonded, tangentially loaded pair rigidly by `angle` about `axis` through its
// centre, prescribing the motion, and return the tangential force on particle 0 before
// and after.
std::pair<Vec3, Vec3> rigid_rotation(const Vec3& axis, double angle) {
  const double R = 50e-9, d = 2 * R - 1e-9;
  auto s = test::pair(R, R, d, dem::Physics{true, true, true, true}, test::material(true), 1e20);
  s.bond_touching_pairs(1e-12);
  const double dt = 1e-12;
  s.set_time_step(dt);
  for (int k = 0; k < 10; ++k) {  // load the tangential spring along y
    s.set_velocity(0, Vec3(0, 1.0, 0));
    s.set_velocity(1, Vec3::Zero());
    s.step();
  }
  const auto& p = s.particles();
  const Vec3 c = 0.5 * (p.x[0] + p.x[1]);
  const Vec3 r0 = p.x[0] - c, r1 = p.x[1] - c;
  s.set_velocity(0, Vec3::Zero());
  s.evaluate();
  const Vec3 before = p.f[0] - p.f[0].dot(r1.normalized()) * r1.normalized();
  const int n = 20000;
  const double w = angle / (n * dt);
  const Vec3 omega = w * axis.normalized();
  for (int k = 1; k <= n; ++k) {
    move_rigidly(s, c, r0, r1, Eigen::AngleAxisd(k * angle / n, axis.normalized()), omega);
    s.evaluate();
  }
  const Vec3 nrm = (p.x[1] - p.x[0]).normalized();
  const Vec3 after = p.f[0] - p.f[0].dot(nrm) * nrm;
  return {before, after};
}
}  // namespace

TEST(Objectivity, RigidRotationRotatesTheTangentialForce) {
  for (const Vec3& axis : {Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3(1, 1, 1)}) {
    const double angle = dem::pi / 2;
    const auto [before, after] = rigid_rotation(axis, angle);
    ASSERT_GT(before.norm(), 0.0);
    const Eigen::AngleAxisd rot(angle, axis.normalized());
    const Vec3 expected = rot * before;
    EXPECT_NEAR(after.norm(), before.norm(), 1e-6 * before.norm()) << axis.transpose();
    EXPECT_LT((after - expected).norm(), 2e-3 * before.norm()) << "axis " << axis.transpose()
        << " after " << after.transpose() << " expected " << expected.transpose();
  }
}

TEST(Objectivity, RigidlyRotatingStickingPairHasNoSpuriousForce) {
  const double R = 50e-9;
  const auto m = test::material(true);
  const double Rs = R / 2;
  const double a_e = std::cbrt(3.0 * dem::pi * m.w * Rs * Rs * (1 - m.nu * m.nu) / m.E);
  const double h_e = a_e * a_e / Rs;
  auto s = test::pair(R, R, 2 * R - h_e, dem::Physics{true, true, false, true}, m, 1e20);
  s.set_time_step(1e-12);
  const auto& p = s.particles();
  const Vec3 c = 0.5 * (p.x[0] + p.x[1]);
  const Vec3 r0 = p.x[0] - c, r1 = p.x[1] - c;
  const Vec3 omega(0, 0, 1e8);
  for (int k = 1; k <= 5000; ++k) {
    move_rigidly(s, c, r0, r1, Eigen::AngleAxisd(k * 1e8 * 1e-12, Vec3::UnitZ()), omega);
    s.evaluate();
  }
  const double scale = 2 * dem::pi * m.w * Rs;
  EXPECT_LT(p.f[0].norm(), 1e-9 * scale);
}

TEST(Periodic, PairAcrossTheBoundaryFeelsTheSameForce) {
  const double R = 50e-9, h = 1e-9, L = 1e-6;
  auto run = [&](double x0) {
    std::vector<Vec3> x{Vec3(x0, 0.3 * L, 0.4 * L), Vec3(x0 + 2 * R - h, 0.3 * L + 1e-9, 0.4 * L)};
    dem::Domain d;
    d.lo = Vec3::Zero();
    d.hi = Vec3::Constant(L);
    d.periodic = {true, true, true};
    auto p = dem::Particles::spheres(x, {R, R}, 6000, 1.0);
    dem::System s(std::move(p), d, test::material(true), dem::Physics{true, true, false, true}, 10e-9);
    s.set_time_step(1e-12);
    s.set_velocity(0, Vec3(0, 0, 1.0));
    s.step();
    return s.particles().f[0];
  };
  const Vec3 inside = run(0.5 * L);
  const Vec3 across = run(L - R);  // the second particle sits beyond L: wrapped to the image
  EXPECT_GT(inside.norm(), 0.0);
  EXPECT_LT((inside - across).norm(), 1e-9 * inside.norm()) << inside.transpose() << " / " << across.transpose();
}

namespace {
struct Snapshot {
  std::vector<Vec3> x, f, w;
  std::size_t breaks;
};
// Positions, forces and spins equal bit for bit (what: the case, in the failure message).
void expect_same_bits(const Snapshot& a, const Snapshot& b, const std::string& what) {
  ASSERT_EQ(a.x.size(), b.x.size()) << what;
  for (std::size_t i = 0; i < a.x.size(); ++i) {
    ASSERT_EQ(a.x[i], b.x[i]) << what << ": particle " << i;
    ASSERT_EQ(a.f[i], b.f[i]) << what << ": particle " << i;
    ASSERT_EQ(a.w[i], b.w[i]) << what << ": particle " << i;
  }
}
Snapshot snapshot(const dem::System& s) {
  return {s.particles().x, s.particles().f, s.particles().w, s.break_log().size()};
}
// A periodic cell strained along z by `factor` per step (set_box before each step, under
// the strain rate that matches it), `steps` steps; each(k) after step k.
void strain_cell_z(dem::System& s, double L, double factor, int steps, const std::function<void(int)>& each = {}) {
  s.set_strain_rate(Vec3(0.0, 0.0, std::log(factor) / s.time_step()));
  double Lz = L;
  for (int k = 0; k < steps; ++k) {
    Lz *= factor;
    s.set_box(Vec3::Zero(), Vec3(L, L, Lz));
    s.step();
    if (each) each(k);
  }
}
Snapshot run_with_threads(int threads, dem::Physics ph, double spacing = 1.98) {
  omp_set_num_threads(threads);
  auto s = test::cluster(8, ph, 50e-9, 11, spacing, 5.0);
  s.run(1500);
  omp_set_num_threads(2);
  return snapshot(s);
}
}  // namespace

TEST(Determinism, BitwiseIdenticalWithOneAndTwoThreads) {
  for (const auto ph : {dem::Physics{true, true, false, true}, dem::Physics{true, true, true, true}}) {
    const auto a = run_with_threads(1, ph);
    // (three threads: a range that receives boundary contributions from two earlier ones)
    for (int threads : {2, 3}) {
      const auto b = run_with_threads(threads, ph);
      ASSERT_NO_FATAL_FAILURE(
          expect_same_bits(a, b, "bonds " + std::to_string(ph.bonds) + " threads " + std::to_string(threads)));
      EXPECT_EQ(a.breaks, b.breaks);
    }
    if (ph.bonds) { EXPECT_GT(a.breaks, 0u) << "the aggregate case should break bonds"; }
  }
}

namespace {
// The compressed cluster on `threads` threads; after 300 steps, the particle farthest along
// +x is given a velocity that carries it 1.2 half-skins in one step, outward (no contact on
// the way), then 20 more steps. Returns the state and the rebuilds of the step after the
// kick (0 or 1).
struct Flung {
  Snapshot state;
  long long rebuilds_at_kick = 0;
};
Flung fling_with_threads(int threads, bool bonds) {
  omp_set_num_threads(threads);
  auto s = test::cluster(8, dem::Physics{true, true, bonds, true}, 50e-9, 11, 1.98, 5.0);
  s.set_thread_policy({false});
  s.run(300);
  std::size_t far = 0;
  for (std::size_t i = 0; i < s.particles().size(); ++i)
    if (s.particles().x[i].x() > s.particles().x[far].x()) far = i;
  const double half_skin = 0.5 * 0.1 * 2 * 50e-9;  // (the fixture's skin)
  s.set_velocity(far, Vec3(1.2 * half_skin / s.time_step(), 0, 0));
  const long long before = s.rebuild_count();
  s.step();
  const long long at_kick = s.rebuild_count() - before;
  s.run(20);
  omp_set_num_threads(2);
  return {snapshot(s), at_kick};
}
}  // namespace

// With two or more threads a step runs without the threads meeting after the kick
// (docs/MODEL.md, Neighbour search). Without bonds each thread walks its pairs before it
// knows whether the step rebuilds, and all walk again from the step's histories when it
// does; with bonds only a step that a drift bound says cannot rebuild runs so, and a
// velocity set between steps must drop that bound. Either way the fling makes the very next
// step rebuild, as on one thread, and the trajectories stay the same bits. (Were the bound
// kept, the step would skip the check; the engine then stops with a logic_error after that
// step's kick. Were the first walk's springs kept, the bits would differ.)
TEST(Determinism, AVelocitySetBetweenStepsStillRebuildsOnTheSameStep) {
  for (const bool bonds : {false, true}) {
    const Flung a = fling_with_threads(1, bonds);
    EXPECT_EQ(a.rebuilds_at_kick, 1) << "bonds " << bonds;
    for (int threads : {2, 3}) {
      Flung b;
      ASSERT_NO_THROW(b = fling_with_threads(threads, bonds)) << threads << " threads, bonds " << bonds;
      EXPECT_EQ(b.rebuilds_at_kick, 1) << threads << " threads, bonds " << bonds;
      ASSERT_NO_FATAL_FAILURE(expect_same_bits(a.state, b.state,
                                               "threads " + std::to_string(threads) + " bonds " + std::to_string(bonds)));
    }
  }
}

namespace {
// A periodic cell of adhesive frictional spheres squeezed along z by the affine velocity
// field (the compaction scene's kinematics: the batched contact loop's affine version).
// bonds: the pairs touching halfway are bonded, and the rest of the squeeze loads and
// breaks their bridges (the bridge lanes' affine version).
Snapshot run_periodic_cell(int threads = 2, bool bonds = false) {
  omp_set_num_threads(threads);
  const double R = 50e-9, L = 1.3e-6;
  const auto [x, r, dom] = test::periodic_gas(400, L, R, 5);
  auto m = test::material(true);
  m.damping = 0.05;
  dem::Guards guards;
  guards.max_overlap = 1e9;  // a random gas: first overlaps are large, and beside the point
  dem::System s(dem::Particles::spheres(x, r, 6000.0, 1.0), dom, m, dem::Physics{true, true, bonds, true}, 10e-9,
                guards);
  s.set_time_step(0.2 * s.contact_time(dem::PlatenContact::Excluded));
  strain_cell_z(s, L, 0.9995, 400, [&](int k) {
    if (bonds && k == 200) { EXPECT_GT(s.bond_touching_pairs(1e-9), 20u); }
  });
  omp_set_num_threads(2);
  return snapshot(s);
}
}  // namespace

// The pairs across a cut between two threads' ranges read their j from its ghost copy
// (forces.cpp); in a periodic cell some of them are pairs across the cell's faces too
// (minimum image of the ghost's position).
TEST(Determinism, PeriodicCellBitwiseIdenticalWithOneTwoAndThreeThreads) {
  const Snapshot a = run_periodic_cell(1);
  for (int threads : {2, 3}) {
    const Snapshot b = run_periodic_cell(threads);
    ASSERT_NO_FATAL_FAILURE(expect_same_bits(a, b, "threads " + std::to_string(threads)));
  }
}

namespace {
// A dilute periodic gas (100 spheres of 10 nm in a 1.3 um cube, 15 m/s in random
// directions: no contact on the way) stretched along z by 1 % per step under a strain rate
// (unloading, far faster than any scene does it). Each stretch maps the build positions
// with the particles, so a particle's drift since the build grows by the stretch as well as
// by its motion: the drift bound of the next step (docs/MODEL.md, Neighbour search) must
// be scaled by the stretch, not kept as it was. Returns the state and the rebuilds.
std::pair<Snapshot, long long> run_stretched_cell(int threads) {
  omp_set_num_threads(threads);
  const double R = 10e-9, L = 1.3e-6;
  const auto [x, r, dom] = test::periodic_gas(100, L, R, 9);
  dem::System s(dem::Particles::spheres(x, r, 6000.0, 1.0), dom, test::material(true),
                dem::Physics{true, true, false, true}, 10e-9);
  s.set_thread_policy({false});
  s.set_time_step(1e-12);
  std::mt19937_64 gen(3);
  std::normal_distribution<double> g(0.0, 1.0);
  for (std::size_t i = 0; i < s.particles().size(); ++i) {
    const Vec3 d(g(gen), g(gen), g(gen));
    s.set_velocity(i, 15.0 * d.normalized());
  }
  strain_cell_z(s, L, 1.01, 400);
  omp_set_num_threads(2);
  return {snapshot(s), s.rebuild_count()};
}
}  // namespace

TEST(Determinism, AStretchingPeriodicCellRebuildsOnTheSameStepsWithEveryThreadCount) {
  const auto [a, rebuilds] = run_stretched_cell(1);
  EXPECT_GE(rebuilds, 3) << "the stretch should force rebuilds";
  for (int threads : {2, 3}) {
    std::pair<Snapshot, long long> b;
    ASSERT_NO_THROW(b = run_stretched_cell(threads)) << threads << " threads";
    EXPECT_EQ(b.second, rebuilds) << threads << " threads";
    ASSERT_NO_FATAL_FAILURE(expect_same_bits(a, b.first, "threads " + std::to_string(threads)));
  }
}

// The force kernel runs the baseline (SSE2) or the AVX2 code, chosen from the CPU
// (KernelIsa): every lane does the same IEEE operations in the same order, so a replica
// gives the same bits on any worker. Checked on the batched contact loop (one and two
// threads, with and without rotation), its affine version in a periodic cell, and the
// intact bridges' lanes (the AVX2 path; the baseline code computes bridges one by one, so
// this compares the lanes with the scalar bridge law): one and two threads (bridges across
// the cut read their j's ghost), without rotation, and in a straining periodic cell.
TEST(Determinism, SameBitsWithEveryInstructionSet) {
  if (!dem::kernel_isa_supported(dem::KernelIsa::Avx2)) GTEST_SKIP() << "this CPU has no AVX2";
  const dem::KernelIsa before = dem::kernel_isa();
  struct Case {
    const char* name;
    std::function<Snapshot()> run;
  };
  const std::vector<Case> cases{
      {"agglomerate", [] { return run_with_threads(1, dem::Physics{true, true, false, true}); }},
      {"agglomerate, two threads", [] { return run_with_threads(2, dem::Physics{true, true, false, true}); }},
      {"aggregate", [] { return run_with_threads(1, dem::Physics{true, true, true, true}); }},
      {"aggregate, two threads", [] { return run_with_threads(2, dem::Physics{true, true, true, true}); }},
      {"aggregate, no rotation", [] { return run_with_threads(1, dem::Physics{true, true, true, false}); }},
      // (a dense lattice: nearly every listed pair touches, so the walk's chunks are full of
      // bridges and contacts, the two ends of its staging arrays meeting)
      {"aggregate, every pair touching", [] { return run_with_threads(1, dem::Physics{true, true, true, true}, 1.9); }},
      {"aggregate in a periodic cell under strain", [] { return run_periodic_cell(2, true); }},
      {"repulsive, no rotation", [] { return run_with_threads(1, dem::Physics{false, true, false, false}); }},
      {"Hertz only", [] { return run_with_threads(1, dem::Physics{false, false, false, false}); }},
      {"periodic cell under strain", [] { return run_periodic_cell(); }}};
  for (const auto& c : cases) {
    dem::set_kernel_isa(dem::KernelIsa::Generic);
    const Snapshot a = c.run();
    dem::set_kernel_isa(dem::KernelIsa::Avx2);
    const Snapshot b = c.run();
    ASSERT_NO_FATAL_FAILURE(expect_same_bits(a, b, c.name));
    double moved = 0.0;
    for (const Vec3& f : a.f) moved = std::max(moved, f.norm());
    EXPECT_GT(moved, 0.0) << c.name << ": no force at all, nothing compared";
    EXPECT_EQ(a.breaks, b.breaks) << c.name;
    if (std::string(c.name).starts_with("aggregate")) { EXPECT_GT(a.breaks, 0u) << c.name << ": no bridge broke"; }
  }
  dem::set_kernel_isa(before);
}

TEST(Determinism, KernelIsaNamesAndChoice) {
  // The names POWDEM_ISA takes (docs/MODEL.md) and their round trip.
  EXPECT_STREQ(dem::kernel_isa_name(dem::KernelIsa::Generic), "generic");
  EXPECT_STREQ(dem::kernel_isa_name(dem::KernelIsa::Avx2), "avx2");
  EXPECT_TRUE(dem::kernel_isa_supported(dem::KernelIsa::Generic));
  EXPECT_EQ(dem::kernel_isa_named("generic", "x"), dem::KernelIsa::Generic);
  // A bad name is an error naming where it came from and what it was.
  try {
    dem::kernel_isa_named("sse9", "POWDEM_ISA=sse9");
    ADD_FAILURE() << "an unknown instruction set was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("POWDEM_ISA=sse9: unknown instruction set"), std::string::npos) << e.what();
  }
  if (dem::kernel_isa_supported(dem::KernelIsa::Avx2)) {
    EXPECT_EQ(dem::kernel_isa_named("avx2", "x"), dem::KernelIsa::Avx2);
  } else {
    EXPECT_THROW(dem::kernel_isa_named("avx2", "x"), std::invalid_argument);
  }
  // Without POWDEM_ISA the best the CPU has is chosen.
  if (!std::getenv("POWDEM_ISA") && dem::kernel_isa_supported(dem::KernelIsa::Avx2)) {
    EXPECT_EQ(dem::kernel_isa(), dem::KernelIsa::Avx2);
  }
  if (!dem::kernel_isa_supported(dem::KernelIsa::Avx2)) {
    EXPECT_THROW(dem::set_kernel_isa(dem::KernelIsa::Avx2), std::invalid_argument);
  }
}
