// The loading controller of the strain-driven scenes (common/scene/loading.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "powdem/scene/loading.hpp"

using namespace powdem::scene;

TEST(Loading, BaseRateFromTheContactTimeOrTheInertialNumber) {
  RateChoice c;
  c.loading_rate = 2e-5;
  c.contact_time = 4e-12;
  c.diameter = 100e-9;
  c.density = 6000.0;
  EXPECT_DOUBLE_EQ(base_strain_rate(c), 2e-5 / 4e-12);
  // A target inertial number without a strength scale falls back to the loading rate.
  c.inertial_number = 0.003;
  EXPECT_DOUBLE_EQ(base_strain_rate(c), 2e-5 / 4e-12);
  // With one: I / (d sqrt(rho / sigma)); 6000 kg/m^3 under 24 MPa: sqrt(rho / sigma) = 0.0158 s/m.
  c.sigma_ref = 24e6;
  const double t_i = 100e-9 * std::sqrt(6000.0 / 24e6);
  EXPECT_DOUBLE_EQ(inertial_time(100e-9, 6000.0, 24e6), t_i);
  EXPECT_DOUBLE_EQ(base_strain_rate(c), 0.003 / t_i);
}

TEST(Loading, ConstantRateStrainIsRateTimesTime) {
  const double rate = 5e6, H0 = 1e-6, dt = 1e-12;
  LoadingController load(rate, 1.0, 1e-3, H0, dt);
  EXPECT_FALSE(load.adaptive());
  EXPECT_DOUBLE_EQ(load.closing_speed(), rate * H0);
  for (int i = 0; i < 1000; ++i) load.advance(load.closing_speed());
  EXPECT_NEAR(load.strain(), rate * 1000 * dt, 1e-12 * rate * 1000 * dt);
  load.adapt({1.0, 1e-9});  // not adaptive: no change whatever the energies
  EXPECT_EQ(load.boost(), 1.0);
}

TEST(Loading, AdaptiveBoostRisesWhileCalmAndFallsBackOnBursts) {
  LoadingController load(1.0, 2.0, 1e-3, 1.0, 1.0);
  ASSERT_TRUE(load.adaptive());
  const powdem::dem::Energies calm{1e-4, 1.0}, burst{1e-2, 1.0}, between{0.7e-3, 1.0};
  load.adapt(calm);
  EXPECT_DOUBLE_EQ(load.boost(), 1.05);
  for (int i = 0; i < 100; ++i) load.adapt(calm);
  EXPECT_DOUBLE_EQ(load.boost(), 2.0);  // capped at adaptive_boost
  load.adapt(between);                  // within [target/2, target]: kept
  EXPECT_DOUBLE_EQ(load.boost(), 2.0);
  load.adapt(burst);
  EXPECT_DOUBLE_EQ(load.boost(), 2.0 / 1.5);
  load.adapt(burst);
  EXPECT_DOUBLE_EQ(load.boost(), 1.0);  // never below the base rate
  EXPECT_DOUBLE_EQ(load.closing_speed(), 1.0);
}

TEST(Loading, StrengthIsCertainOnlyWellAfterAClearFall) {
  StrengthWatch w;
  EXPECT_FALSE(w.certain_after(0.01, 5.0));
  EXPECT_FALSE(w.certain_after(0.02, 10.0));   // the maximum
  EXPECT_FALSE(w.certain_after(0.03, 7.0));    // below 3/4 of it, but within 0.02 strain
  EXPECT_FALSE(w.certain_after(0.05, 8.0));    // 0.03 after, but not below 3/4
  EXPECT_TRUE(w.certain_after(0.05, 7.4));
  StrengthWatch rising;
  for (int i = 1; i <= 100; ++i) EXPECT_FALSE(rising.certain_after(0.001 * i, double(i)));
}
