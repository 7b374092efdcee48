#include <gtest/gtest.h>

#include "powdem/analysis/behaviour.hpp"

using namespace powdem::analysis;

namespace {
// Curve from a function of strain on a uniform grid 0..0.15.
template <class F>
BehaviourInput curve(F f, bool bonded = true) {
  BehaviourInput in;
  in.bonded = bonded;
  for (int i = 0; i <= 300; ++i) {
    const double e = 0.0005 * i;
    in.strain.push_back(e);
    in.stress.push_back(f(e));
  }
  return in;
}
}  // namespace

TEST(Behaviour, AgglomerateIsDecidedByBondState) {
  // Even a curve that would look brittle is an agglomerate when there are no bridges.
  auto in = curve([](double e) { return e < 0.03 ? e : 0.001; }, false);
  const auto r = classify_behaviour(in);
  EXPECT_EQ(r.kind, Behaviour::agglomerate);
  EXPECT_EQ(to_string(r.kind), "agglomerate");
  EXPECT_NEAR(r.retained_fraction, 0.001 / 0.0295, 1e-9);  // the numbers are still computed
}

TEST(Behaviour, BrittleByStressDrop) {
  // Peak 1 at 0.03, falls linearly to 0.2 at 0.05: below 50 % within 0.05 of the peak.
  auto in = curve([](double e) { return e <= 0.03 ? e / 0.03 : std::max(0.2, 1.0 - 40.0 * (e - 0.03)); });
  const auto r = classify_behaviour(in);
  EXPECT_EQ(r.kind, Behaviour::brittle);
  EXPECT_TRUE(r.by_stress_drop);
  EXPECT_FALSE(r.by_fragments);
  EXPECT_NEAR(r.peak_strain, 0.03, 1e-12);
  EXPECT_NEAR(r.retained_fraction, 0.2, 1e-12);
  EXPECT_TRUE(r.window_complete);
}

TEST(Behaviour, SlowDecayBeyondTheWindowIsNotBrittle) {
  // Falls to 50 % only at strain 0.03 + 0.08: outside the 0.05 window.
  auto in = curve([](double e) { return e <= 0.03 ? e / 0.03 : 1.0 - 6.25 * (e - 0.03); });
  const auto r = classify_behaviour(in);
  EXPECT_EQ(r.kind, Behaviour::plastic);
  EXPECT_NEAR(r.retained_fraction, 1.0 - 6.25 * 0.05, 1e-9);
}

TEST(Behaviour, BrittleByFragments) {
  // Stress retained, but the sample split into two large pieces (60 % + 35 %).
  auto in = curve([](double e) { return e <= 0.03 ? e / 0.03 : 0.8; });
  std::vector<Edge> edges;
  for (std::size_t i = 1; i < 60; ++i) edges.emplace_back(i - 1, i);
  for (std::size_t i = 61; i < 95; ++i) edges.emplace_back(i - 1, i);
  in.fragments = find_fragments(100, edges, 10);  // 5 single debris particles
  const auto r = classify_behaviour(in);
  EXPECT_EQ(r.kind, Behaviour::brittle);
  EXPECT_TRUE(r.by_fragments);
  EXPECT_FALSE(r.by_stress_drop);
  EXPECT_EQ(r.significant_fragments, 2u);
  EXPECT_DOUBLE_EQ(r.largest_fraction, 0.6);
}

TEST(Behaviour, PlasticPlateauWithDiffuseBreaks) {
  // Small drop then a plateau; debris only (largest 95 %); breaks spread over the strain.
  auto in = curve([](double e) { return e <= 0.045 ? e / 0.045 : 0.95; });
  in.breaks.assign(in.strain.size(), 1.0);
  std::vector<Edge> edges;
  for (std::size_t i = 1; i < 95; ++i) edges.emplace_back(i - 1, i);
  in.fragments = find_fragments(100, edges, 10);
  const auto r = classify_behaviour(in);
  EXPECT_EQ(r.kind, Behaviour::plastic);
  EXPECT_EQ(r.significant_fragments, 1u);
  EXPECT_NEAR(r.retained_fraction, 0.95, 1e-12);
  // 21 of the 301 points lie within +-0.005 of the peak strain 0.045
  EXPECT_NEAR(r.break_peak_fraction, 21.0 / 301.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.total_breaks, 301.0);
}

TEST(Behaviour, RejectsBadInput) {
  BehaviourInput in;
  EXPECT_THROW(classify_behaviour(in), std::invalid_argument);
  in.strain = {0.0, 0.1};
  in.stress = {0.0};
  EXPECT_THROW(classify_behaviour(in), std::invalid_argument);
}
