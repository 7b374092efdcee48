// System::save_state / restore_state (checkpoint.cpp): a System restored from a checkpoint
// continues bit for bit as the one that wrote it (with one or two threads), saving changes
// nothing in the trajectory, and bytes that do not fit the System are refused with a clear
// error that leaves it unchanged. Also the guard classification of the engine's messages.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <omp.h>
#include "cluster_fixture.hpp"
#include "powdem/dem/bytes.hpp"

namespace {

using namespace powdem;
using dem::Vec3;

struct State {
  std::vector<Vec3> x, v, w, f;
  std::vector<dem::BreakEvent> breaks;
  std::vector<dem::Platen> platens;
  long long step = 0;
  double time = 0.0;
  std::size_t pairs = 0;
};

State state_of(const dem::System& s) {
  return {s.particles().x, s.particles().v, s.particles().w, s.particles().f, s.break_log(), s.platens(),
          s.step_count(), s.time(), s.pair_count()};
}

void expect_identical(const State& a, const State& b) {
  ASSERT_EQ(a.step, b.step);
  ASSERT_EQ(a.time, b.time);
  ASSERT_EQ(a.pairs, b.pairs);
  ASSERT_EQ(a.x.size(), b.x.size());
  for (std::size_t i = 0; i < a.x.size(); ++i) {
    ASSERT_EQ(a.x[i], b.x[i]) << "particle " << i;
    ASSERT_EQ(a.v[i], b.v[i]) << "particle " << i;
    ASSERT_EQ(a.w[i], b.w[i]) << "particle " << i;
    ASSERT_EQ(a.f[i], b.f[i]) << "particle " << i;
  }
  ASSERT_EQ(a.breaks.size(), b.breaks.size());
  for (std::size_t k = 0; k < a.breaks.size(); ++k) {
    EXPECT_EQ(a.breaks[k].a, b.breaks[k].a);
    EXPECT_EQ(a.breaks[k].b, b.breaks[k].b);
    EXPECT_EQ(a.breaks[k].step, b.breaks[k].step);
    EXPECT_EQ(a.breaks[k].position, b.breaks[k].position);
  }
  ASSERT_EQ(a.platens.size(), b.platens.size());
  for (std::size_t q = 0; q < a.platens.size(); ++q) {
    EXPECT_EQ(a.platens[q].point, b.platens[q].point);
    EXPECT_EQ(a.platens[q].force, b.platens[q].force);
  }
}

const dem::Physics kBonded{true, true, true, true};
const dem::Physics kContacts{true, true, false, true};

// A compressed cluster between platens (bridges break from ~step 600 at this speed): run 700
// steps, save, run 800 more; a fresh System built the same way, restored, runs the same 800
// steps with 1 or 2 threads and ends in the same state bit for bit.
TEST(Checkpoint, RestoredSystemContinuesBitForBit) {
  for (const auto ph : {kContacts, kBonded}) {
    auto a = test::cluster(6, ph, 50e-9, 11, 1.98, 5.0);
    a.run(700);
    const auto bytes = a.save_state();
    const std::size_t breaks_at_save = a.break_log().size();
    a.run(800);
    const State ref = state_of(a);
    if (ph.bonds) { EXPECT_GT(ref.breaks.size(), breaks_at_save) << "the test should break bridges after the save"; }
    for (int threads : {1, 2}) {
      omp_set_num_threads(threads);
      auto b = test::cluster(6, ph, 50e-9, 11, 1.98, 5.0);
      b.restore_state(bytes);
      EXPECT_EQ(b.step_count(), 700);
      EXPECT_EQ(b.break_log().size(), breaks_at_save);
      b.run(800);
      expect_identical(ref, state_of(b));
      omp_set_num_threads(2);
    }
  }
}

// Saving between steps changes nothing: a run saving after every step equals one that never
// saves; and the bytes are a function of the state (saving twice gives the same bytes).
TEST(Checkpoint, SavingDoesNotPerturbTheRun) {
  auto a = test::cluster(5, kBonded, 50e-9, 3, 1.98, 5.0);
  auto b = test::cluster(5, kBonded, 50e-9, 3, 1.98, 5.0);
  a.run(1200);
  for (int k = 0; k < 1200; ++k) {
    b.step();
    const auto s1 = b.save_state();
    if (k % 200 == 0) { EXPECT_EQ(s1, b.save_state()); }
  }
  expect_identical(state_of(a), state_of(b));
}

// A periodic cell under imposed strain (set_box every step, strain rate set, rebuilds with
// the mapped build positions): the restored System follows the same path.
TEST(Checkpoint, PeriodicCellUnderStrain) {
  const double L0 = 1.2e-6, R = 50e-9;
  const auto [x, r, dom] = test::periodic_gas(200, L0, R, 5);
  dem::Guards g;
  g.max_overlap = 1e9;
  auto make = [&] {
    auto m = test::material(true);
    m.damping = 0.05;
    dem::System s(dem::Particles::spheres(x, r, 6000.0, 1.0), dom, m, kContacts, 0.2 * R, g);
    s.set_time_step(0.2 * s.contact_time(dem::PlatenContact::Excluded));
    return s;
  };
  const double shrink = 0.9995;
  auto drive = [&](dem::System& s, double& Lz, int steps) {
    s.set_strain_rate(Vec3(0, 0, std::log(shrink) / s.time_step()));
    for (int k = 0; k < steps; ++k) {
      Lz *= shrink;
      s.set_box(Vec3::Zero(), Vec3(L0, L0, Lz));
      s.step();
    }
  };
  auto a = make();
  double Lz = L0;
  drive(a, Lz, 300);
  const auto bytes = a.save_state();
  const double Lz_saved = Lz;
  drive(a, Lz, 400);
  EXPECT_GT(a.rebuild_count(), 2);
  auto b = make();
  b.restore_state(bytes);
  EXPECT_EQ(b.domain().hi.z(), Lz_saved);
  double Lz2 = Lz_saved;
  drive(b, Lz2, 400);
  expect_identical(state_of(a), state_of(b));
  EXPECT_EQ(a.rebuild_count(), b.rebuild_count());
}

// What does not fit is refused, naming it, and the System is left as it was.
TEST(Checkpoint, RefusesBytesThatDoNotFit) {
  auto a = test::cluster(4, kBonded, 50e-9, 3);
  a.run(50);
  const auto bytes = a.save_state();
  auto expect_refused = [&](dem::System& s, const std::vector<std::uint8_t>& b, const std::string& words) {
    const State before = state_of(s);
    try {
      s.restore_state(b);
      ADD_FAILURE() << "accepted; expected an error with '" << words << "'";
    } catch (const dem::CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
    expect_identical(before, state_of(s));
  };
  auto other_count = test::cluster(5, kBonded, 50e-9, 3);
  expect_refused(other_count, bytes, "saved with 64 particles, restored into 125");
  auto other_physics = test::cluster(4, kContacts, 50e-9, 3);
  expect_refused(other_physics, bytes, "physics");
  auto other_sample = test::cluster(4, kBonded, 50e-9, 4);  // other radii
  expect_refused(other_sample, bytes, "radii");
  auto no_platens = test::cluster(4, kBonded, 50e-9, 3, 1.98, 0.5, false);
  expect_refused(no_platens, bytes, "platens");
  auto same = test::cluster(4, kBonded, 50e-9, 3);
  auto corrupt = bytes;
  corrupt[corrupt.size() / 2] ^= 0x10;
  expect_refused(same, corrupt, "checksum");
  auto truncated = bytes;
  truncated.resize(bytes.size() - 100);
  expect_refused(same, truncated, "checksum");
  auto version = bytes;
  version[8] = 99;  // the version word after the magic (checksum fixed up)
  version.resize(version.size() - 8);
  {
    dem::ByteWriter w;
    w.bytes() = version;
    version = w.finish();
  }
  expect_refused(same, version, "format version 99");
  expect_refused(same, {1, 2, 3}, "too short");
  same.restore_state(bytes);  // and the right bytes are taken
  EXPECT_EQ(same.step_count(), 50);
}

// The guard behind a NumericalError, from the engine's own messages.
TEST(Guards, KindsFromTheEngineMessages) {
  // Two particles driven into each other until the pair overlap guard fires.
  {
    auto s = test::pair(50e-9, 50e-9, 99e-9, kContacts, test::material(false));
    s.set_time_step(1e-11);
    s.guards().max_overlap = 0.05;
    s.set_velocity(0, Vec3(200.0, 0, 0));
    try {
      s.run(2000);
      ADD_FAILURE() << "no guard fired";
    } catch (const dem::NumericalError& e) {
      EXPECT_EQ(dem::guard_kind(e), dem::GuardKind::PairOverlap) << e.what();
      EXPECT_STREQ(dem::guard_name(dem::guard_kind(e)), "pair_overlap");
      EXPECT_EQ(dem::guard_step(e), s.step_count()) << e.what();
    }
  }
  // A particle driven into a platen.
  {
    auto s = test::cluster(2, kContacts, 50e-9, 3, 2.2, 0.0);
    s.guards().max_overlap = 0.05;
    s.set_platen_velocity(1, Vec3(0, 0, -100.0));
    try {
      s.run(20000);
      ADD_FAILURE() << "no guard fired";
    } catch (const dem::NumericalError& e) {
      EXPECT_EQ(dem::guard_kind(e), dem::GuardKind::PlatenOverlap) << e.what();
      EXPECT_EQ(dem::guard_step(e), s.step_count());
    }
  }
  // A particle thrown out of the open domain (no freezing).
  {
    auto s = test::pair(50e-9, 50e-9, 300e-9, kContacts, test::material(false));
    s.set_time_step(1e-9);
    s.set_velocity(0, Vec3(-1e3, 0, 0));
    try {
      s.run(100);
      ADD_FAILURE() << "no guard fired";
    } catch (const dem::NumericalError& e) {
      EXPECT_EQ(dem::guard_kind(e), dem::GuardKind::LeftDomain) << e.what();
    }
  }
  // A non-finite velocity.
  {
    auto s = test::pair(50e-9, 50e-9, 300e-9, kContacts, test::material(false));
    s.set_velocity(0, Vec3(std::nan(""), 0, 0));
    try {
      s.step();
      ADD_FAILURE() << "no guard fired";
    } catch (const dem::NumericalError& e) {
      EXPECT_EQ(dem::guard_kind(e), dem::GuardKind::NonFinite) << e.what();
    }
  }
  EXPECT_EQ(dem::guard_step(dem::NumericalError("no step here")), -1);
}

}  // namespace
