// `powdem report`: index.html + gnuplot figures (PNG and SVG) + CSVs of every number shown
// (docs/REPORTS.md). Figures follow Balakrishnan et al., Acta Mater. 58 (2010) 802:
// Weibull plots (Fig. 6, Eqs. 9-10), sigma_0 against particle size (Fig. 7, with Rumpf's
// Eq. 11), typical stress-strain curves with bridge breaks (Figs. 3a, 4a, 5a), closed-die
// compaction (Section 5). This file puts the sections (report_common.hpp) together.
#include "report.hpp"

#include "client.hpp"
#include "powdem/io/curve_plot.hpp"
#include "report_common.hpp"

namespace powdem::client {

std::vector<std::string> write_report(const std::string& db_file, const std::vector<ReportJob>& jobs,
                                      const std::string& title, const std::string& out_dir,
                                      const std::string& gnuplot) {
  if (jobs.empty()) throw ClientError(kUsage, "report: no jobs");
  if (!io::gnuplot_available(gnuplot))
    throw ClientError(kError, "report: '" + gnuplot + "' not found on PATH (install gnuplot-nox)");
  DbReader db(db_file);
  // Compaction jobs get their own figure and table (no strength: no Weibull plot, no size
  // scaling); every other section is over the jobs with a scalar strength.
  std::vector<JobData> data;
  std::vector<ReportJob> strength_jobs;
  std::vector<long long> compacts;
  for (const auto& j : jobs) {
    if (db.job(j.job).value("test", std::string()) == "compact") {
      compacts.push_back(j.job);
      continue;
    }
    data.push_back(load_job(db, j.job));
    strength_jobs.push_back(j);
  }
  report::Context c;
  c.out = out_dir;
  c.fig = c.out / "figures";
  c.dat = c.out / "data";
  c.gnuplot = gnuplot;
  report::fs::create_directories(c.fig);
  report::fs::create_directories(c.dat);

  // The order of the calls is that of the warnings on the page.
  const std::string weibull = report::weibull_section(data, c);
  const std::string curves = report::curves_section(db, data, c) + report::sections_section(db, data, c);
  const std::string compaction = report::compaction_section(db, compacts, c);
  const std::string scaling = report::scaling_section(data, strength_jobs, c);
  const std::string conditions = report::conditions_section(data, strength_jobs, c);
  report::write_index(db_file, title, data.size() + compacts.size(), conditions, scaling, weibull, curves, compaction,
                      c);
  return c.written;
}

}  // namespace powdem::client
