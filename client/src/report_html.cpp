// `powdem report`: the conditions table (jobs.csv) and index.html, which puts the sections
// together (figures referenced relatively: the folder opens from disk).
#include <ctime>
#include <sstream>
#include "report_common.hpp"

namespace powdem::client::report {

using nlohmann::json;

std::string conditions_section(const std::vector<JobData>& data, const std::vector<ReportJob>& strength_jobs,
                               Context& c) {
  std::vector<std::string>& warnings = c.warnings;
  std::ostringstream jobs_csv, table;
  jobs_csv << "job,name,bond_state,diameter_m,mu,particles,replicas_used,excluded_failed,excluded_not_quasi_static,"
              "excluded_cancelled,excluded_unfinished,ls_sigma0_Pa,ls_m,ls_r2,mle_sigma0_Pa,mle_sigma0_ci_low_Pa,"
              "mle_sigma0_ci_high_Pa,mle_m,mle_m_unbiased,mle_m_ci_low,mle_m_ci_high,ad_statistic,ad_p_value,"
              "ad_reject,mean_D,mean_Z,mean_rumpf_Pa,behaviours,fragments,wall_time_s,typical_replica\n";
  table << "<table><tr><th>job</th><th>condition</th><th>used</th><th>excluded</th><th>σ<sub>0</sub> MLE (MPa), 95 %</th>"
           "<th>m MLE, 95 %</th><th>m unbiased</th><th>least squares σ<sub>0</sub> (MPa), m, r²</th>"
           "<th>A*² (p)</th><th>mean D</th><th>mean Z</th><th>behaviour</th><th>fragments</th><th>wall time (s)</th></tr>\n";
  for (std::size_t i = 0; i < data.size(); ++i) {
    const JobData& d = data[i];
    const json& w = d.weibull;
    auto wv = [&](const char* a, const char* b) { return w.is_object() ? num(w[a][b]) : std::nan(""); };
    auto wci = [&](const char* b, int k) { return w.is_object() ? num(w["mle"][b][k]) : std::nan(""); };
    const long long used = static_cast<long long>(d.strengths.size());
    std::string excluded;
    for (const auto& [k, v] : d.excluded)
      if (v > 0) excluded += (excluded.empty() ? "" : ", ") + std::to_string(v) + " " + k;
    jobs_csv << d.job << "," << csv_text(d.info.value("name", std::string())) << "," << d.info.value("bond_state", "")
             << "," << exact(num(d.info["diameter"])) << "," << exact(d.mu) << "," << d.info.value("particles", 0LL)
             << "," << used << "," << d.excluded.at("failed") << "," << d.excluded.at("not_quasi_static") << ","
             << d.excluded.at("cancelled") << "," << d.excluded.at("unfinished") << ","
             << exact(wv("least_squares", "sigma0")) << "," << exact(wv("least_squares", "m")) << ","
             << exact(wv("least_squares", "r2")) << "," << exact(wv("mle", "sigma0")) << ","
             << exact(wci("sigma0_ci", 0)) << "," << exact(wci("sigma0_ci", 1)) << "," << exact(wv("mle", "m")) << ","
             << exact(wv("mle", "m_unbiased")) << "," << exact(wci("m_ci", 0)) << "," << exact(wci("m_ci", 1)) << ","
             << exact(wv("goodness_of_fit", "statistic")) << "," << exact(wv("goodness_of_fit", "p_value")) << ","
             << (w.is_object() && w["goodness_of_fit"].value("reject", false) ? "true" : "false") << ","
             << exact(d.mean_D) << "," << exact(d.mean_Z) << "," << exact(d.mean_rumpf) << ","
             << counts_text(d.behaviours) << "," << counts_text(d.fragments) << "," << exact(d.wall_time) << ","
             << d.median_index << "\n";
    table << "<tr><td>" << d.job << "</td><td>" << html(condition_label(d, strength_jobs[i].swept)) << "</td><td>" << used
          << "</td><td>" << html(excluded.empty() ? "0" : excluded) << "</td><td>" << fmt(wv("mle", "sigma0"), "%.4g", 1e-6)
          << " [" << fmt(wci("sigma0_ci", 0), "%.4g", 1e-6) << ", " << fmt(wci("sigma0_ci", 1), "%.4g", 1e-6)
          << "]</td><td>" << fmt(wv("mle", "m"), "%.3g") << " [" << fmt(wci("m_ci", 0), "%.3g") << ", "
          << fmt(wci("m_ci", 1), "%.3g") << "]</td><td>" << fmt(wv("mle", "m_unbiased"), "%.3g") << "</td><td>"
          << fmt(wv("least_squares", "sigma0"), "%.4g", 1e-6) << ", " << fmt(wv("least_squares", "m"), "%.3g") << ", "
          << fmt(wv("least_squares", "r2"), "%.3f") << "</td><td>" << fmt(wv("goodness_of_fit", "statistic"), "%.3f")
          << " (" << fmt(wv("goodness_of_fit", "p_value"), "%.2f") << ")</td><td>" << fmt(d.mean_D, "%.3f")
          << "</td><td>" << fmt(d.mean_Z, "%.2f") << "</td><td>" << html(counts_text(d.behaviours)) << "</td><td>"
          << html(counts_text(d.fragments)) << "</td><td>" << fmt(d.wall_time, "%.1f") << "</td></tr>\n";
    if (w.is_object())
      for (const auto& x : w["warnings"]) warnings.push_back("job " + std::to_string(d.job) + ": " + x.get<std::string>());
  }
  table << "</table>\n";
  write_text(c.out / "jobs.csv", jobs_csv.str());
  return data.empty() ? std::string() : "<h2>Conditions</h2>\n" + table.str();
}

void write_index(const std::string& db_file, const std::string& title, std::size_t job_count,
                 const std::string& conditions, const std::string& scaling, const std::string& weibull,
                 const std::string& curves, const std::string& compaction, Context& c) {
  const std::vector<std::string>& warnings = c.warnings;
  std::ostringstream h;
  const std::time_t now = std::time(nullptr);
  char when[64];
  std::strftime(when, sizeof when, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" << html(title) << "</title>\n"
    << "<style>body{font-family:sans-serif;margin:1.5em;max-width:1400px;color:#222}"
       "table{border-collapse:collapse;font-size:0.85em}td,th{border:1px solid #bbb;padding:3px 6px;text-align:right}"
       "td:nth-child(2),th{text-align:left}th{background:#eef}figure{display:inline-block;margin:0.5em;vertical-align:top}"
       "figcaption{font-size:0.85em;max-width:640px}img{border:1px solid #ddd;width:560px}.warn{color:#a33}</style></head><body>\n"
    << "<h1>" << html(title) << "</h1>\n<p>Database <code>" << html(fs::absolute(db_file).string()) << "</code>, "
    << job_count << " job(s), generated " << when << ". ";
  // The CSVs of the sections shown (a report of compaction jobs only has no strengths).
  if (!conditions.empty())
    h << "Strengths in MPa; the CSV files give every number in SI units (Pa, m): "
         "<a href=\"jobs.csv\">jobs.csv</a>, <a href=\"weibull-points.csv\">weibull-points.csv</a>, "
         "<a href=\"size-scaling.csv\">size-scaling.csv</a>"
      << (compaction.empty() ? "" : ", <a href=\"data/compaction.csv\">data/compaction.csv</a>")
      << ". Replicas that failed or flagged themselves not quasi-static are excluded from every fit and counted.";
  else if (!compaction.empty())
    h << "Stresses in MPa; <a href=\"data/compaction.csv\">data/compaction.csv</a> gives every number in SI units "
         "(Pa).";
  h << "</p>\n";
  h << conditions;
  if (!warnings.empty()) {
    h << "<h2>Warnings</h2><ul class=\"warn\">";
    for (const auto& w : warnings) h << "<li>" << html(w) << "</li>";
    h << "</ul>\n";
  }
  h << scaling << weibull << curves << compaction << "</body></html>\n";
  write_text(c.out / "index.html", h.str());
  c.written.insert(c.written.begin(), (c.out / "index.html").string());
}

}  // namespace powdem::client::report
