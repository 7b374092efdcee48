// `powdem report`: closed-die compaction (docs/COMPACTION.md; the paper's Section 5): the
// curves of every replica of every compaction job on one figure, axial stress against
// relative density on a log stress axis, and the numbers read off the curves
// (data/compaction.csv).
#include <cmath>
#include <map>
#include <sstream>
#include <utility>
#include "powdem/io/curve_csv.hpp"
#include "report_common.hpp"

namespace powdem::client::report {

using nlohmann::json;

namespace {

struct CompactJob {
  long long job = 0;
  json info;                            // DbReader::job
  std::vector<std::pair<long long, io::CurveTable>> curves;  // replica index, curve.csv
  std::vector<std::string> csv;         // the curves' text, in the same order
  std::vector<bool> not_quasi_static;   // the replica's quasi-static check failed, same order
};

CompactJob load_compact_job(DbReader& db, long long job) {
  CompactJob c;
  c.job = job;
  c.info = db.job(job);
  std::map<long long, bool> slow;  // replica index -> quasi_static == false (DbReader::replicas)
  for (const auto& r : db.replicas(job)) slow[r["index"].get<long long>()] = r["quasi_static"] == false;
  for (const auto& row : db.curves(job)) {
    const std::string text = row["csv"].get<std::string>();
    io::CurveTable t = io::parse_curve_csv(text, "job " + std::to_string(job) + " curve " + row["index"].dump());
    if (!t.has("relative_density") || !t.has("stress_axial") || t.columns.empty() || t.columns[0].empty()) continue;
    c.curves.emplace_back(row["index"].get<long long>(), std::move(t));
    c.csv.push_back(text);
    c.not_quasi_static.push_back(slow[row["index"].get<long long>()]);
  }
  return c;
}

// The axial stress at relative density rho, linear between the curve points around it; NaN
// where the curve does not reach it.
double stress_at_density(const io::CurveTable& t, double rho) {
  const auto& x = t.columns[t.index_of("relative_density")];
  const auto& y = t.columns[t.index_of("stress_axial")];
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (x[k] < rho) continue;
    if (k == 0) return y[0];
    return y[k - 1] + (rho - x[k - 1]) / (x[k] - x[k - 1]) * (y[k] - y[k - 1]);
  }
  return std::nan("");
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  int n = 0;
  for (double x : v)
    if (std::isfinite(x)) s += x, ++n;
  return n ? s / n : std::nan("");
}

std::string compact_label(const json& info) {
  const json& spec = info["spec"];
  const json& c = spec.is_object() && spec.contains("compact") ? spec["compact"] : json::object();
  return info.value("bond_state", "?") + ", " + fmt(num(info["diameter"]), "%.4g", 1e9) + " nm, " +
         (c.contains("samples") ? c["samples"].dump() : std::string("100")) + " x " + info["particles"].dump() +
         // a loading rate the spec sets (the default preset's otherwise)
         (c.contains("numerics") && c["numerics"].contains("inertial_number")
              ? ", I = " + fmt(num(c["numerics"]["inertial_number"]), "%.3g")
              : std::string());
}

}  // namespace

std::string compaction_section(DbReader& db, const std::vector<long long>& job_ids, Context& c) {
  const fs::path& dat = c.dat;
  std::vector<CompactJob> jobs;
  for (long long job : job_ids) jobs.push_back(load_compact_job(db, job));
  bool any = false;
  for (const auto& j : jobs) any |= !j.curves.empty();
  if (!any) return {};
  std::ostringstream body, table, csv;
  body << "set datafile separator ','\nset title 'Closed-die compaction (Section 5)'\n"
       << "set xlabel 'relative density'\nset ylabel 'axial stress (MPa)'\nset logscale y\nset format y '%g'\n"
       << "set grid\nset key bottom right box opaque font 'sans,9'\nplot ";
  csv << "job,condition,replicas,final_density,stress_axial_Pa,lateral_ratio,stress_at_050_Pa,stress_at_055_Pa,"
         "stress_at_060_Pa,heterogeneity_start,heterogeneity_end\n";
  table << "<table><tr><th>job</th><th>condition</th><th>replicas</th><th>final density</th>"
           "<th>axial stress at 0.5 / 0.55 / 0.6 (MPa)</th><th>final axial stress (MPa)</th><th>lateral / axial</th>"
           "<th>heterogeneity (CV) start → end</th></tr>\n";
  bool first = true;
  for (std::size_t ji = 0; ji < jobs.size(); ++ji) {
    const CompactJob& j = jobs[ji];
    if (j.curves.empty()) continue;
    const std::string colour = kColours[ji % 8];
    std::size_t n_slow = 0;
    for (bool b : j.not_quasi_static) n_slow += b;
    // A replica whose quasi-static check failed is drawn dashed and said so in the label.
    const std::string label =
        compact_label(j.info) + (n_slow == 0 ? std::string()
                                             : n_slow == j.curves.size() ? std::string(", not quasi-static")
                                                                          : ", " + std::to_string(n_slow) + " not quasi-static (dashed)");
    std::vector<double> rho_end, s_end, ratio, s50, s55, s60, h0, h1;
    for (std::size_t k = 0; k < j.curves.size(); ++k) {
      const auto& [index, t] = j.curves[k];
      const std::string stem = "compact-job" + std::to_string(j.job) + "-replica" + std::to_string(index);
      write_text(dat / (stem + ".csv"), j.csv[k]);
      const auto col = [&](const char* name) { return std::to_string(t.index_of(name) + 1); };
      body << (first ? "" : ", \\\n     ") << "'../data/" << stem << ".csv' skip 1 using " << col("relative_density")
           << ":($" << col("stress_axial") << " > 0 ? $" << col("stress_axial") << "*1e-6 : NaN) with lines lw 1.5 lc rgb '"
           << colour << "' " << (j.not_quasi_static[k] ? "dt 2 " : "") << (k == 0 ? "title " + gp_quote("job " + std::to_string(j.job) + ": " + label) + " noenhanced"
                                        : std::string("notitle"));
      first = false;
      const auto& rho = t.columns[t.index_of("relative_density")];
      const auto& sa = t.columns[t.index_of("stress_axial")];
      rho_end.push_back(rho.back());
      s_end.push_back(sa.back());
      if (t.has("stress_lateral") && sa.back() > 0) ratio.push_back(t.columns[t.index_of("stress_lateral")].back() / sa.back());
      s50.push_back(stress_at_density(t, 0.5));
      s55.push_back(stress_at_density(t, 0.55));
      s60.push_back(stress_at_density(t, 0.6));
      if (t.has("heterogeneity")) {
        h0.push_back(t.columns[t.index_of("heterogeneity")].front());
        h1.push_back(t.columns[t.index_of("heterogeneity")].back());
      }
    }
    csv << j.job << "," << csv_text(label) << "," << j.curves.size() << "," << exact(mean_of(rho_end)) << ","
        << exact(mean_of(s_end)) << "," << exact(mean_of(ratio)) << "," << exact(mean_of(s50)) << ","
        << exact(mean_of(s55)) << "," << exact(mean_of(s60)) << "," << exact(mean_of(h0)) << "," << exact(mean_of(h1))
        << "\n";
    table << "<tr><td>" << j.job << "</td><td>" << html(label) << "</td><td>" << j.curves.size() << "</td><td>"
          << fmt(mean_of(rho_end), "%.3f") << "</td><td>" << fmt(mean_of(s50), "%.3g", 1e-6) << " / "
          << fmt(mean_of(s55), "%.3g", 1e-6) << " / " << fmt(mean_of(s60), "%.3g", 1e-6) << "</td><td>"
          << fmt(mean_of(s_end), "%.3g", 1e-6) << "</td><td>" << fmt(mean_of(ratio), "%.2f") << "</td><td>"
          << fmt(mean_of(h0), "%.3f") << " → " << fmt(mean_of(h1), "%.3f") << "</td></tr>\n";
  }
  table << "</table>\n";
  write_text(dat / "compaction.csv", csv.str());
  c.plot("compaction", body.str(), 720, 560);
  return "<h2>Closed-die compaction</h2>\n" + table.str() +
         "<figure><a href=\"figures/compaction.svg\"><img style=\"width:720px\" src=\"figures/compaction.png\" alt=\"compaction curves\"></a>"
         "<figcaption>Axial stress (virial of the contact forces, averaged over each curve interval) against the "
         "relative density of the periodic volume element, closed die (x and y fixed), one line per replica, one "
         "colour per job (the paper's Section 5). Means over the replicas in the table; stresses at 0.5 / 0.55 / 0.6 "
         "interpolated on each curve, '-' where not reached. Data: <a href=\"data/compaction.csv\">compaction.csv</a> "
         "and data/compact-job*.csv.</figcaption></figure>\n";
}

}  // namespace powdem::client::report
