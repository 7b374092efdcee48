// io::weibull_json: the JSON and text forms of one condition's Weibull analysis, checked
// against a hand example (five strengths, values computed independently in Python: median
// ranks and least squares by the formulas of Eqs. 9-10, the MLE by bisection of
// g(m) = sum s^m ln s / sum s^m - 1/m - mean ln s).
#include <cmath>
#include <gtest/gtest.h>
#include "powdem/io/weibull_json.hpp"

namespace {

using powdem::io::weibull_json;
using powdem::io::weibull_json_text;

const std::vector<double> kStrengths = {10e6, 12e6, 13e6, 15e6, 17e6};

TEST(WeibullJson, HandExampleNumbersInPascal) {
  const auto a = powdem::analysis::analyse_weibull(kStrengths);
  const auto w = weibull_json(a, {{"failed", 2}, {"not_quasi_static", 1}});
  EXPECT_EQ(w["n"], 5);
  EXPECT_EQ(w["minimum_replicas"], 5);
  EXPECT_EQ(w["excluded"]["failed"], 2);
  EXPECT_EQ(w["excluded"]["not_quasi_static"], 1);
  EXPECT_NEAR(w["least_squares"]["m"].get<double>(), 5.050632965871884, 1e-9);
  EXPECT_NEAR(w["least_squares"]["sigma0"].get<double>(), 14525911.990935013, 1e-3);
  EXPECT_NEAR(w["least_squares"]["r2"].get<double>(), 0.9878560194090892, 1e-12);
  EXPECT_NEAR(w["mle"]["m"].get<double>(), 6.2059442837258985, 1e-6);
  EXPECT_NEAR(w["mle"]["sigma0"].get<double>(), 14421414.78816963, 1e-1);
  EXPECT_EQ(w["mle"]["confidence"], 0.95);
  // The intervals contain the estimates; the unbiased m is below the MLE (b_5 ~ 0.69).
  const auto& ci = w["mle"]["sigma0_ci"];
  EXPECT_LT(ci[0].get<double>(), 14421414.78816963);
  EXPECT_GT(ci[1].get<double>(), 14421414.78816963);
  EXPECT_LT(w["mle"]["m_ci"][0].get<double>(), 6.2059);
  EXPECT_GT(w["mle"]["m_ci"][1].get<double>(), 6.2060);
  EXPECT_NEAR(w["mle"]["m_unbiased"].get<double>() / 6.2059442837258985, 0.69, 0.02);
  EXPECT_EQ(w["goodness_of_fit"]["test"], "anderson-darling");
  EXPECT_TRUE(w["goodness_of_fit"]["p_value"].is_number());
  EXPECT_FALSE(w["goodness_of_fit"]["reject"].get<bool>());
  EXPECT_TRUE(w["warnings"].is_array());
  EXPECT_TRUE(w["mle"]["method"].is_string());
}

TEST(WeibullJson, BelowMinimumTheIntervalsAreNull) {
  const auto a = powdem::analysis::analyse_weibull({10e6, 12e6, 15e6});
  const auto w = weibull_json(a);
  EXPECT_EQ(w["n"], 3);
  EXPECT_FALSE(w["enough"].get<bool>());
  EXPECT_TRUE(w["mle"]["sigma0_ci"][0].is_null());
  EXPECT_TRUE(w["mle"]["m_unbiased"].is_null());
  EXPECT_EQ(w["excluded"]["failed"], 0);
  EXPECT_FALSE(w["warnings"].empty());
  // JSON round trip: null stays null (no NaN in the text).
  EXPECT_EQ(nlohmann::json::parse(w.dump()), w);
}

TEST(WeibullJson, TextIsInMegapascal) {
  const auto w = weibull_json(powdem::analysis::analyse_weibull(kStrengths), {{"failed", 2}});
  const std::string t = weibull_json_text(w);
  EXPECT_NE(t.find("sigma0 = 14.42 MPa"), std::string::npos) << t;
  EXPECT_NE(t.find("sigma0 = 14.53 MPa, m = 5.05"), std::string::npos) << t;
  EXPECT_NE(t.find("excluded: 2 failed"), std::string::npos) << t;
  EXPECT_NE(t.find("(95 %)"), std::string::npos) << t;
}

}  // namespace
