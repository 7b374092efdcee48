#include "powdem/io/weibull_json.hpp"

#include <cmath>
#include <cstdio>

namespace powdem::io {

using nlohmann::json;

namespace {
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json pair(const std::array<double, 2>& v) { return json::array({number(v[0]), number(v[1])}); }

std::string fmt(const json& v, const char* format, double scale = 1.0) {
  if (!v.is_number()) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v.get<double>() * scale);
  return buffer;
}
std::string interval(const json& v, const char* format, double scale = 1.0) {
  if (!v.is_array() || v.size() != 2 || !v[0].is_number()) return "[-]";
  return "[" + fmt(v[0], format, scale) + ", " + fmt(v[1], format, scale) + "]";
}
}  // namespace

json weibull_json(const analysis::WeibullAnalysis& a, const WeibullExclusions& excluded, int minimum_replicas) {
  json ex = {{"failed", 0}, {"not_quasi_static", 0}};
  for (const auto& [reason, count] : excluded) ex[reason] = count;
  const auto& ls = a.least_squares;
  const auto& mle = a.mle;
  const auto& g = a.goodness_of_fit;
  return {
      {"n", a.n},
      {"enough", a.enough},
      {"minimum_replicas", minimum_replicas},
      {"excluded", ex},
      {"least_squares",
       {{"sigma0", number(ls.sigma0)}, {"m", number(ls.m)}, {"r2", number(ls.r2)},
        {"method", "median ranks P_f = (i - 0.3)/(N + 0.4), least squares of ln(-ln(1 - P_f)) on ln sigma (Eqs. 9-10)"}}},
      {"mle",
       {{"sigma0", number(mle.sigma0)}, {"m", number(mle.m)}, {"m_unbiased", number(mle.m_unbiased)},
        {"unbiasing_factor", number(mle.unbiasing_factor)}, {"sigma0_ci", pair(mle.sigma0_ci)},
        {"m_ci", pair(mle.m_ci)}, {"confidence", number(mle.confidence)}, {"method", mle.method}}},
      {"goodness_of_fit",
       {{"test", g.test}, {"a2", number(g.a2)}, {"statistic", number(g.statistic)}, {"p_value", number(g.p_value)},
        {"alpha", number(g.alpha)}, {"critical_value", number(g.critical_value)},
        {"critical_value_stephens", number(g.critical_value_stephens)}, {"reject", g.reject}}},
      {"warnings", a.warnings},
  };
}

std::string weibull_json_text(const json& w) {
  const json& mle = w.at("mle");
  const json& ls = w.at("least_squares");
  const json& g = w.at("goodness_of_fit");
  std::string excluded;
  long long total = 0;
  for (const auto& [reason, count] : w.at("excluded").items()) {
    if (count.get<long long>() == 0) continue;
    excluded += (excluded.empty() ? "" : ", ") + std::to_string(count.get<long long>()) + " " + reason;
    total += count.get<long long>();
  }
  const std::string conf = fmt(mle["confidence"], "%.0f", 100.0) + " %";
  std::string s = "Weibull (n = " + std::to_string(w.at("n").get<int>()) + " replicas" +
                  (total > 0 ? "; excluded: " + excluded : std::string()) + ")\n";
  s += "  MLE:           sigma0 = " + fmt(mle["sigma0"], "%.4g", 1e-6) + " MPa " +
       interval(mle["sigma0_ci"], "%.4g", 1e-6) + ", m = " + fmt(mle["m"], "%.3g") + " " +
       interval(mle["m_ci"], "%.3g") + " (" + conf + "), unbiased m = " + fmt(mle["m_unbiased"], "%.3g") + "\n";
  s += "  least squares: sigma0 = " + fmt(ls["sigma0"], "%.4g", 1e-6) + " MPa, m = " + fmt(ls["m"], "%.3g") +
       ", r2 = " + fmt(ls["r2"], "%.4f") + "\n";
  s += "  " + g.value("test", std::string("anderson-darling")) + ": A*2 = " + fmt(g["statistic"], "%.3f") +
       ", p = " + fmt(g["p_value"], "%.3f") + ", critical value " + fmt(g["critical_value"], "%.3f") +
       (g.value("reject", false) ? " (Weibull law rejected)" : "");
  for (const auto& warning : w.at("warnings")) s += "\n  warning: " + warning.get<std::string>();
  return s;
}

}  // namespace powdem::io
