// Checkpoints of whole replicas through the runner (docs/FORMATS.md, "Checkpoints"): a
// checkpoint taken at a deterministic point (after step N, a test-only trigger), read back
// and continued, gives curve.csv and result.json (timings aside) identical byte for byte to
// the uninterrupted run, for an agglomerate, a bonded aggregate that breaks bridges and a
// compaction through packing into compaction; taking checkpoints changes nothing; a
// checkpoint of another spec or test, or a damaged one, is refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <sstream>
#include "powdem/io/curve_csv.hpp"
#include "powdem/io/replica.hpp"
#include "powdem/io/spec.hpp"
#include "regression_fixture.hpp"

using namespace powdem;
using nlohmann::json;

namespace {

json crush_json(const std::string& bond_state, double strain_max) {
  ::setenv("POWDEM_CACHE", regression::cache_dir().c_str(), 1);
  return json{{"test", "crush"},
              {"bond_state", bond_state},
              {"diameter", 1e-7},
              {"particles", 500},
              {"seed", regression::kSeed},
              {"crush", {{"strain_max", strain_max}}},
              {"sample", {{"packing_particles", regression::kPackingParticles}}}};
}

using io::without_timings;

struct Taken {
  std::vector<std::uint8_t> bytes;
  io::CheckpointSummary summary;
};

// Runs `spec` taking a checkpoint after each of the loading stage's steps in `at` (counted
// by the polls: one per step), on `threads` threads.
io::ReplicaOutput run_taking(const json& spec, std::vector<long long> at, std::vector<Taken>& taken, int threads = 1) {
  io::ReplicaOptions o;
  o.threads = threads;
  long long polls = 0;
  auto asked = std::chrono::steady_clock::now();
  bool polled = false;
  o.checkpoints.due = [&] {
    ++polls;
    asked = std::chrono::steady_clock::now();
    polled = std::find(at.begin(), at.end(), polls) != at.end();
    return polled;
  };
  o.checkpoints.write = [&](std::vector<std::uint8_t> b, const io::CheckpointSummary& s) {
    // From the poll that said yes to the bytes in hand: the cost of taking one (the packed
    // compaction's checkpoint is not polled for).
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - asked).count();
    if (polled)
      std::printf("[measured] checkpoint of %s at step %lld: %zu bytes, taken in %.2f ms\n", s.test.c_str(), s.step,
                  b.size(), ms);
    polled = false;
    taken.push_back({std::move(b), s});
  };
  return io::run_replica(spec, o);
}

io::ReplicaOutput resume_from(const json& spec, const std::vector<std::uint8_t>& bytes, int threads = 1) {
  io::ReplicaOptions o;
  o.threads = threads;
  o.checkpoints.resume = bytes;
  return io::run_replica(spec, o);
}

void expect_same_outputs(const io::ReplicaOutput& ref, const io::ReplicaOutput& got, const std::string& what) {
  EXPECT_EQ(ref.curve_csv, got.curve_csv) << what;
  EXPECT_EQ(without_timings(ref.result).dump(), without_timings(got.result).dump()) << what;
}

// Curve rows (step, breaks) with breaks before and after `step`.
std::pair<double, double> breaks_around(const std::string& csv, long long step) {
  const auto t = io::parse_curve_csv(csv, "curve.csv");
  const auto& s = t.column("step");
  const auto& bt = t.column("breaks_tensile");
  const auto& bs = t.column("breaks_shear");
  double before = 0.0, after = 0.0;
  for (std::size_t k = 0; k < s.size(); ++k) (s[k] <= double(step) ? before : after) += bt[k] + bs[k];
  return {before, after};
}

void crush_round_trip(const std::string& bond_state, double strain_max) {
  const json spec = crush_json(bond_state, strain_max);
  const io::ReplicaOutput ref = io::run_replica(spec, {});
  const long long steps = ref.result.at("steps").get<long long>();
  ASSERT_GT(steps, 1000);
  std::vector<Taken> taken;
  // Early (stress rising), mid-run and near the end; not on a curve point or a progress step.
  const std::vector<long long> at = {steps / 10 + 7, steps / 2 + 3, steps - 211};
  const io::ReplicaOutput with = run_taking(spec, at, taken);
  expect_same_outputs(ref, with, bond_state + ": taking checkpoints changed the run");
  ASSERT_EQ(taken.size(), at.size());
  for (std::size_t k = 0; k < taken.size(); ++k) {
    EXPECT_EQ(taken[k].summary.step, at[k]);
    EXPECT_EQ(taken[k].summary.test, "crush");
    EXPECT_EQ(taken[k].summary.bytes, taken[k].bytes.size());
    const io::CheckpointSummary read = io::checkpoint_summary(taken[k].bytes);
    EXPECT_EQ(read.step, at[k]);
    EXPECT_EQ(read.spec_hash, io::spec_hash(spec));
    // The resumed run on two threads: the engine is bitwise identical across thread counts.
    const io::ReplicaOutput resumed = resume_from(spec, taken[k].bytes, k == 1 ? 2 : 1);
    expect_same_outputs(ref, resumed, bond_state + ": resumed from step " + std::to_string(at[k]));
  }
  std::printf("[measured] checkpoint %s 500 particles: %zu bytes (%.0f per particle) at step %lld of %lld\n",
              bond_state.c_str(), taken[1].bytes.size(), double(taken[1].bytes.size()) / 500.0, at[1], steps);
  if (bond_state == "aggregate") {
    // Bridges break on both sides of the middle checkpoint: the break log and the bridge
    // states went through it.
    const auto [before, after] = breaks_around(ref.curve_csv, at[1]);
    EXPECT_GT(before, 0.0);
    EXPECT_GT(after, 0.0);
  }
}

}  // namespace

TEST(CrushCheckpoint, AgglomerateResumesBitForBit) { crush_round_trip("agglomerate", 0.04); }

TEST(CrushCheckpoint, AggregateBreakingBridgesResumesBitForBit) { crush_round_trip("aggregate", 0.05); }

// Through the preparation of 8 samples and the packing stage into compaction: the checkpoint
// at the start of the compaction stage (the packed volume element) and one mid-compaction
// both continue to the uninterrupted result.
TEST(CompactCheckpoint, PackedAndMidCompactionResumeBitForBit) {
  const json spec = regression::compact_spec_json(8, 100, 0.4);
  const io::ReplicaOutput ref = io::run_replica(spec, {});
  const long long steps = ref.result.at("steps").get<long long>();
  ASSERT_GT(steps, 1000);
  std::vector<Taken> taken;
  // The second one late: the part resumed on two threads is short (a loaded machine makes
  // two-thread steps slow; the result does not depend on it).
  const long long late = 3 * steps / 4 + 5;
  const io::ReplicaOutput with = run_taking(spec, {late}, taken);
  expect_same_outputs(ref, with, "compaction: taking checkpoints changed the run");
  ASSERT_EQ(taken.size(), 2u);  // the packed one and the one asked for
  EXPECT_EQ(taken[0].summary.step, 0);
  EXPECT_EQ(taken[1].summary.step, late);
  EXPECT_EQ(taken[1].summary.test, "compact");
  EXPECT_GT(taken[1].summary.strain, 0.0);
  for (std::size_t k = 0; k < taken.size(); ++k)
    expect_same_outputs(ref, resume_from(spec, taken[k].bytes, k == 1 ? 2 : 1),
                        "compaction resumed from step " + std::to_string(taken[k].summary.step));
  std::printf("[measured] checkpoint compact 8x100: %zu bytes (%.0f per particle) at step %lld of %lld\n",
              taken[1].bytes.size(), double(taken[1].bytes.size()) / 800.0, taken[1].summary.step, steps);
}

namespace {
std::string resume_error(const json& spec, const std::vector<std::uint8_t>& bytes) {
  try {
    resume_from(spec, bytes);
  } catch (const io::CheckpointError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a CheckpointError: ") + e.what();
  }
  return "accepted";
}
}  // namespace

// A checkpoint resumes only the spec that wrote it; damaged bytes are refused with a reason.
TEST(CrushCheckpoint, CheckpointOfAnotherSpecIsRefused) {
  const json spec = crush_json("agglomerate", 0.01);
  std::vector<Taken> taken;
  run_taking(spec, {500}, taken);
  ASSERT_EQ(taken.size(), 1u);
  const auto& bytes = taken[0].bytes;
  json other_seed = spec;
  other_seed["seed"] = regression::kSeed + 1;
  EXPECT_NE(resume_error(other_seed, bytes).find("another spec"), std::string::npos) << resume_error(other_seed, bytes);
  json other_strain = spec;
  other_strain["crush"]["strain_max"] = 0.02;
  EXPECT_NE(resume_error(other_strain, bytes).find("another spec"), std::string::npos);
  const json compact = regression::compact_spec_json(8, 100, 0.4);
  EXPECT_NE(resume_error(compact, bytes).find("'crush' replica"), std::string::npos) << resume_error(compact, bytes);
  auto damaged = bytes;
  damaged[damaged.size() / 3] ^= 0x01;
  EXPECT_NE(resume_error(spec, damaged).find("checksum"), std::string::npos) << resume_error(spec, damaged);
  EXPECT_NE(resume_error(spec, {'P', 'D', 'M'}).find("too short"), std::string::npos);
  // A spec that spells out a default runs the same replica: same hash, accepted.
  json explicit_default = spec;
  explicit_default["numerics"]["dt_safety"] = 0.3;
  EXPECT_EQ(io::spec_hash(explicit_default), io::spec_hash(spec));
  EXPECT_EQ(resume_error(explicit_default, bytes), "accepted");
  EXPECT_EQ(resume_error(spec, bytes), "accepted");
}
