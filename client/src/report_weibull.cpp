// `powdem report`: the Weibull plot of each job (the paper's Fig. 6, Eqs. 9-10): median
// ranks, the least-squares and maximum-likelihood lines and the band of the MLE intervals;
// weibull-points.csv.
#include <algorithm>
#include <cmath>
#include <sstream>
#include "report_common.hpp"

namespace powdem::client::report {

using nlohmann::json;

std::string weibull_section(const std::vector<JobData>& data, Context& c) {
  const fs::path& out = c.out;
  const fs::path& dat = c.dat;
  std::ostringstream points_csv;
  points_csv << "job,rank,replica,strength_Pa,P_f,ln_strength_MPa,ln_ln\n";
  for (const JobData& d : data) {
    const std::string stem = "weibull-job" + std::to_string(d.job);
    if (!d.analysis) {
      c.warnings.push_back(d.no_fit);
      continue;
    }
    const auto& a = *d.analysis;
    const std::size_t n = d.strengths.size();
    std::ostringstream pts, lines;
    for (std::size_t i = 0; i < n; ++i) {
      const double p = (static_cast<double>(i + 1) - 0.3) / (static_cast<double>(n) + 0.4);  // Eq. 9
      const double x = std::log(d.strengths[i] * 1e-6), y = std::log(-std::log(1 - p));
      pts << exact(x) << " " << exact(y) << "\n";
      points_csv << d.job << "," << i + 1 << "," << d.used_index[i] << "," << exact(d.strengths[i]) << "," << exact(p)
                 << "," << exact(x) << "," << exact(y) << "\n";
    }
    const double lo = std::log(d.strengths.front() * 1e-6), hi = std::log(d.strengths.back() * 1e-6);
    const double pad = std::max(0.1 * (hi - lo), 0.02);
    const bool band = a.enough && std::isfinite(a.mle.sigma0_ci[0]) && std::isfinite(a.mle.m_ci[0]);
    for (int k = 0; k <= 80; ++k) {
      const double x = lo - pad + (hi - lo + 2 * pad) * k / 80.0;
      const double y_ls = a.least_squares.m * (x - std::log(a.least_squares.sigma0 * 1e-6));
      const double y_mle = a.mle.m * (x - std::log(a.mle.sigma0 * 1e-6));
      double ymin = y_mle, ymax = y_mle;
      if (band)  // envelope of the lines with sigma_0 and m inside their intervals
        for (double m : a.mle.m_ci)
          for (double s0 : a.mle.sigma0_ci) {
            const double y = m * (x - std::log(s0 * 1e-6));
            ymin = std::min(ymin, y), ymax = std::max(ymax, y);
          }
      lines << exact(x) << " " << exact(y_ls) << " " << exact(y_mle) << " " << exact(ymin) << " " << exact(ymax) << "\n";
    }
    write_text(dat / (stem + "-points.dat"), pts.str());
    write_text(dat / (stem + "-lines.dat"), lines.str());
    const std::string conf = fmt(a.mle.confidence, "%.0f", 100) + " %";
    std::ostringstream body;
    body << "set title " << gp_quote("job " + std::to_string(d.job) + ": " + condition_label(d, json())) << " noenhanced\n"
         << "set xlabel 'ln(σ / MPa)'\nset ylabel 'ln(−ln(1 − P_f))'\nset grid\n"
         << "set key bottom right box opaque font 'sans,9'\nplot ";
    if (band)
      body << "'../data/" << stem << "-lines.dat' using 1:4:5 with filledcurves lc rgb '#c6dbef' title "
           << gp_quote("MLE, " + conf + " interval band") << ", \\\n     ";
    body << "'../data/" << stem << "-lines.dat' using 1:2 with lines lw 2 dt 2 lc rgb '#c0504d' title "
         << gp_quote("least squares: σ_0 = " + fmt(a.least_squares.sigma0, "%.3g", 1e-6) + " MPa, m = " +
                     fmt(a.least_squares.m, "%.3g"))
         << " noenhanced, \\\n     '../data/" << stem << "-lines.dat' using 1:3 with lines lw 2 lc rgb '#1f4e9c' title "
         << gp_quote("MLE: σ_0 = " + fmt(a.mle.sigma0, "%.3g", 1e-6) + " MPa, m = " + fmt(a.mle.m, "%.3g"))
         << " noenhanced, \\\n     '../data/" << stem << "-points.dat' using 1:2 with points pt 7 ps 1 lc rgb 'black' title "
         << gp_quote("replicas (median ranks, n = " + std::to_string(n) + ")") << " noenhanced";
    c.plot(stem, body.str());
  }
  write_text(out / "weibull-points.csv", points_csv.str());
  if (data.empty()) return {};
  std::ostringstream h;
  h << "<h2>Weibull plots</h2>\n";
  for (const JobData& d : data) {
    if (!d.analysis) continue;
    const std::string stem = "weibull-job" + std::to_string(d.job);
    h << "<figure><a href=\"figures/" << stem << ".svg\"><img src=\"figures/" << stem << ".png\" alt=\"Weibull plot job "
      << d.job << "\"></a><figcaption>Job " << d.job << " (" << html(condition_label(d, json())) << "): ln(−ln(1−P<sub>f</sub>)) "
      << "against ln σ with median ranks P<sub>f</sub> = (i−0.3)/(N+0.4) (Eqs. 9-10, Fig. 6); dashed: least squares; "
         "solid: maximum likelihood; shaded: the lines with σ<sub>0</sub> and m inside their 95 % intervals.</figcaption></figure>\n";
  }
  return h.str();
}

}  // namespace powdem::client::report
