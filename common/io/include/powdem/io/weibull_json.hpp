#pragma once
// One condition's Weibull analysis (analysis::analyse_weibull, docs/STATISTICS.md) as JSON
// (SI units: Pa) and as text for people (MPa). The replicas left out of the fit are counted
// by reason ("failed", "not_quasi_static", ...): they are never fitted (docs/REPORTS.md).
#include <map>
#include <string>
#include <nlohmann/json.hpp>
#include "powdem/analysis/weibull_analysis.hpp"

namespace powdem::io {

// Reason -> replicas excluded for it. "failed" and "not_quasi_static" are always written
// (0 when absent); other reasons (e.g. "cancelled", "unfinished") only when given.
using WeibullExclusions = std::map<std::string, long long>;

// {n, enough, minimum_replicas, excluded {...}, least_squares {sigma0, m, r2, method},
//  mle {sigma0, m, m_unbiased, unbiasing_factor, sigma0_ci [lo, hi], m_ci [lo, hi],
//       confidence, method}, goodness_of_fit {test, a2, statistic, p_value, alpha,
//  critical_value, critical_value_stephens, reject}, warnings [...]}.
// Numbers that do not exist (NaN: intervals below minimum_replicas) are null.
nlohmann::json weibull_json(const analysis::WeibullAnalysis& analysis, const WeibullExclusions& excluded = {},
                            int minimum_replicas = analysis::WeibullOptions{}.min_replicas);

// The text form of weibull_json's output: strengths in MPa, several lines, no trailing newline.
std::string weibull_json_text(const nlohmann::json& w);

}  // namespace powdem::io
