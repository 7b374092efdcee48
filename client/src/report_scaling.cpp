// `powdem report`: sigma_0 against particle size (the paper's Fig. 7), log-log, one
// power-law fit per group with Rumpf's estimate (Eq. 11) beside it; size-scaling.csv.
#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>
#include "powdem/analysis/weibull_scaling.hpp"
#include "report_common.hpp"

namespace powdem::client::report {

using nlohmann::json;

namespace {

// Size-scaling group: bond state and every other swept value except the diameter.
std::string group_key(const JobData& d, const json& swept) {
  std::string s = d.info.value("bond_state", "?") + ", mu = " + fmt(d.mu, "%.3g");
  if (swept.is_object())
    for (const auto& [k, v] : swept.items())
      if (k != "diameter" && k != "bond_state" && k != "material.mu") s += ", " + k + " = " + (v.is_string() ? v.get<std::string>() : v.dump());
  return s;
}

struct Group {
  std::string key;
  std::vector<const JobData*> jobs;
  std::vector<analysis::SizeScalingPoint> points, fit_points;
  std::optional<analysis::SizeScalingFit> fit;
  std::string no_fit;
};

std::vector<Group> size_scaling_groups(const std::vector<JobData>& data, const std::vector<ReportJob>& jobs) {
  std::vector<Group> groups;
  for (std::size_t i = 0; i < data.size(); ++i) {
    const JobData& d = data[i];
    const std::string key = group_key(d, jobs[i].swept);
    auto g = std::find_if(groups.begin(), groups.end(), [&](const Group& x) { return x.key == key; });
    if (g == groups.end()) groups.push_back({key, {}, {}, {}, std::nullopt, {}}), g = groups.end() - 1;
    g->jobs.push_back(&d);
    if (!d.analysis) continue;
    // Plotted always; fitted only with intervals (>= minimum_replicas): below, the point has
    // no error bar and stays out of the fit.
    auto p = analysis::size_scaling_point(num(d.info["diameter"]), *d.analysis, d.mean_rumpf);
    if (!d.analysis->enough) p.sigma0_ci = {p.sigma0, p.sigma0};
    else g->fit_points.push_back(p);
    g->points.push_back(p);
  }
  for (auto& g : groups) {
    try {
      g.fit = analysis::fit_size_scaling(g.fit_points);
    } catch (const std::invalid_argument& e) {
      g.no_fit = std::to_string(g.fit_points.size()) + " job(s) with intervals (at least 5 replicas each): " + e.what();
    }
  }
  return groups;
}

}  // namespace

std::string scaling_section(const std::vector<JobData>& data, const std::vector<ReportJob>& strength_jobs, Context& c) {
  const fs::path& out = c.out;
  const fs::path& dat = c.dat;
  std::vector<std::string>& warnings = c.warnings;
  const std::vector<Group> groups = size_scaling_groups(data, strength_jobs);
  std::ostringstream scaling_csv, body7;
  scaling_csv << "group,jobs,exponent,exponent_ci_low,exponent_ci_high,prefactor,chi2,dof,chi2_p_value,"
                 "rumpf_exponent,rumpf_prefactor\n";
  body7 << "set logscale xy\nset xlabel 'primary particle diameter 2R (nm)'\nset ylabel 'σ_0 (MPa)'\n"
        << "set grid\nset key outside right top vertical box font 'sans,9'\nset format y '%g'\nset format x '%g'\nplot ";
  bool first = true, any_point = false;
  double dmin = 1e300, dmax = 0;
  for (const JobData& d : data) dmin = std::min(dmin, num(d.info["diameter"])), dmax = std::max(dmax, num(d.info["diameter"]));
  for (std::size_t gi = 0; gi < groups.size(); ++gi) {
    const Group& g = groups[gi];
    const std::string colour = kColours[gi % 8];
    const std::string stem = "scaling-" + std::to_string(gi + 1);
    std::ostringstream pts, line;
    for (const auto& p : g.points)
      pts << exact(p.diameter * 1e9) << " " << exact(p.sigma0 * 1e-6) << " " << exact(p.sigma0_ci[0] * 1e-6) << " "
          << exact(p.sigma0_ci[1] * 1e-6) << " " << (std::isfinite(p.rumpf) ? exact(p.rumpf * 1e-6) : "NaN") << "\n";
    write_text(dat / (stem + "-points.dat"), pts.str());
    if (g.points.empty()) continue;
    any_point = true;
    auto sep = [&] { body7 << (first ? "" : ", \\\n     "); first = false; };
    sep();
    body7 << "'../data/" << stem << "-points.dat' using 1:2:3:4 with yerrorbars pt 7 ps 1.2 lc rgb '" << colour
          << "' title " << gp_quote(g.key + " (MLE, 95 %)") << " noenhanced";
    if (g.fit) {
      const auto& f = *g.fit;
      for (int k = 0; k <= 40; ++k) {
        const double dd = dmin * std::pow(dmax / dmin, k / 40.0);
        line << exact(dd * 1e9) << " " << exact(analysis::power_law(f.law, dd) * 1e-6) << " "
             << (f.has_rumpf ? exact(analysis::power_law(f.rumpf, dd) * 1e-6) : "NaN") << "\n";
      }
      write_text(dat / (stem + "-line.dat"), line.str());
      sep();
      body7 << "'../data/" << stem << "-line.dat' using 1:2 with lines lw 2 lc rgb '" << colour << "' title "
            << gp_quote("fit: n = " + fmt(f.law.exponent, "%.3g") + " [" + fmt(f.exponent_ci[0], "%.3g") + ", " +
                        fmt(f.exponent_ci[1], "%.3g") + "]")
            << " noenhanced";
      if (f.has_rumpf) {
        sep();
        body7 << "'../data/" << stem << "-line.dat' using 1:3 with lines lw 1.5 dt 2 lc rgb '" << colour << "' title "
              << gp_quote("Rumpf (Eq. 11): n = " + fmt(f.rumpf.exponent, "%.3g")) << " noenhanced";
      }
      scaling_csv << csv_text(g.key) << "," << f.jobs << "," << exact(f.law.exponent) << "," << exact(f.exponent_ci[0])
                  << "," << exact(f.exponent_ci[1]) << "," << exact(f.law.prefactor) << "," << exact(f.chi2) << ","
                  << f.dof << "," << exact(f.chi2_p_value) << "," << exact(f.rumpf.exponent) << ","
                  << exact(f.rumpf.prefactor) << "\n";
      for (const auto& w : f.warnings) warnings.push_back(g.key + ": " + w);
    } else {
      scaling_csv << csv_text(g.key) << "," << g.points.size() << ",,,,,,,,,\n";
      warnings.push_back(g.key + ": no size-scaling fit (" + g.no_fit + ")");
    }
    bool rumpf_points = false;
    for (const auto& p : g.points) rumpf_points |= std::isfinite(p.rumpf);
    if (rumpf_points) {
      sep();
      body7 << "'../data/" << stem << "-points.dat' using 1:5 with points pt 6 ps 1.2 lc rgb '" << colour << "' title "
            << gp_quote("Rumpf, mean per job") << " noenhanced";
    }
  }
  write_text(out / "size-scaling.csv", scaling_csv.str());
  if (any_point) {
    // A margin of a factor 1.6 on each side, so that no point or error bar sits on the border.
    const std::string xrange = "set xrange [" + exact(dmin * 1e9 / 1.6) + ":" + exact(dmax * 1e9 * 1.6) + "]\n";
    c.plot("size-scaling", "set title 'Characteristic strength against particle size (Fig. 7)'\n" + xrange + body7.str(),
           960, 560);
  }
  if (!any_point) return {};
  std::ostringstream h;
  h << "<h2>Size scaling</h2>\n<figure><a href=\"figures/size-scaling.svg\"><img style=\"width:820px\" src=\"figures/size-scaling.png\" "
       "alt=\"sigma_0 against particle size\"></a><figcaption>Maximum-likelihood σ<sub>0</sub> of each job with its "
       "95 % interval against the primary particle diameter (log-log, the paper's Fig. 7); solid lines: "
       "σ<sub>0</sub> = C (2R)<sup>−n</sup> fitted by weighted least squares (fit_size_scaling); dashed: the same "
       "law fitted to Rumpf's estimate (Eq. 11), open circles its mean per job.</figcaption></figure>\n";
  bool any_fit = false;
  for (const auto& g : groups) any_fit |= g.fit.has_value();
  if (any_fit)
    h << "<table><tr><th>group</th><th>jobs</th><th>n (95 %)</th><th>C (Pa m<sup>n</sup>)</th><th>χ² / dof</th>"
         "<th>Rumpf n</th></tr>\n";
  for (const auto& g : groups) {
    if (!g.fit) continue;
    const auto& f = *g.fit;
    h << "<tr><td>" << html(g.key) << "</td><td>" << f.jobs << "</td><td>" << fmt(f.law.exponent, "%.3g") << " ["
      << fmt(f.exponent_ci[0], "%.3g") << ", " << fmt(f.exponent_ci[1], "%.3g") << "]</td><td>"
      << fmt(f.law.prefactor, "%.3g") << "</td><td>" << fmt(f.chi2, "%.2f") << " / " << f.dof << "</td><td>"
      << (f.has_rumpf ? fmt(f.rumpf.exponent, "%.3g") : "-") << "</td></tr>\n";
  }
  if (any_fit) h << "</table>\n";
  return h.str();
}

}  // namespace powdem::client::report
