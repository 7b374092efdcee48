// `powdem report`: the typical stress-strain curve of each job (the paper's Figs. 3a, 4a,
// 5a), the replica nearest the median strength, with the cumulative bridge breaks by mode
// for aggregates on a second axis.
#include <map>
#include <sstream>
#include <utility>
#include "powdem/io/curve_csv.hpp"
#include "report_common.hpp"

namespace powdem::client::report {

using nlohmann::json;

std::string curves_section(DbReader& db, const std::vector<JobData>& data, Context& c) {
  const fs::path& dat = c.dat;
  std::map<long long, std::pair<std::string, bool>> curve_of;  // job -> stem, with breaks
  for (const JobData& d : data) {
    if (d.median_index < 0) continue;
    std::string csv;
    for (const auto& row : db.curves(d.job))
      if (row["index"] == d.median_index) csv = row["csv"];
    if (csv.empty()) continue;
    const std::string stem = "curve-job" + std::to_string(d.job);
    write_text(dat / (stem + ".csv"), csv);
    const io::CurveTable t = io::read_curve_csv((dat / (stem + ".csv")).string());
    if (!t.has("strain") || !t.has("stress")) continue;
    auto col = [&](const char* name) { return std::to_string(t.index_of(name) + 1); };
    bool breaks = false;  // agglomerates have no bridges: no second axis
    for (const char* name : {"breaks_tensile", "breaks_shear"})
      if (t.has(name))
        for (double v : t.columns[t.index_of(name)]) breaks |= v > 0;
    // The curve CSV counts the breaks per curve interval; the figure shows them cumulated
    // (data/STEM-breaks.csv), so the bursts are the steps and the totals the end values.
    double tensile = 0, shear = 0;
    if (breaks) {
      const auto& strain = t.columns[t.index_of("strain")];
      std::ostringstream cum;
      cum << "strain,breaks_tensile_cumulative,breaks_shear_cumulative\n";
      for (std::size_t k = 0; k < strain.size(); ++k) {
        if (t.has("breaks_tensile")) tensile += t.columns[t.index_of("breaks_tensile")][k];
        if (t.has("breaks_shear")) shear += t.columns[t.index_of("breaks_shear")][k];
        cum << exact(strain[k]) << "," << exact(tensile) << "," << exact(shear) << "\n";
      }
      write_text(dat / (stem + "-breaks.csv"), cum.str());
    }
    std::ostringstream body;
    body << "set datafile separator ','\nset title "
         << gp_quote("job " + std::to_string(d.job) + ", replica " + std::to_string(d.median_index) +
                     " (nearest the median strength, " +
                     fmt(d.strengths[(d.strengths.size() - 1) / 2], "%.3g", 1e-6) + " MPa)")
         << " noenhanced\nset xlabel 'axial strain'\nset ylabel 'stress (MPa)'\nset grid\nset ytics nomirror\n";
    // The key under the plot, never over a curve (a stress still rising at the end reaches
    // the top right, the cumulative breaks the top left); one curve needs no key.
    if (breaks)
      body << "set bmargin 5.5\nset key at screen 0.5,0.02 center bottom horizontal box font 'sans,9'\n"
           << "set y2label 'bridge breaks (cumulative)'\nset y2tics\nset y2range [0:*]\n";
    else
      body << "unset key\n";
    body << "plot '../data/" << stem << ".csv' skip 1 using " << col("strain") << ":($" << col("stress")
         << "*1e-6) with lines lw 2 lc rgb '#1f4e9c' title 'stress'";
    if (breaks)
      body << ", \\\n     '../data/" << stem << "-breaks.csv' skip 1 using 1:2 axes x1y2 with lines lw 1.5 dt 2 "
           << "lc rgb '#c0504d' title " << gp_quote("tensile breaks (" + fmt(tensile, "%.0f") + ")")
           << ", \\\n     '' skip 1 using 1:3 axes x1y2 with lines lw 1.5 dt 4 lc rgb '#4f8a3a' title "
           << gp_quote("shear breaks (" + fmt(shear, "%.0f") + ")");
    c.plot(stem, body.str(), 640, breaks ? 480 : 440);
    curve_of[d.job] = {stem, breaks};
  }
  if (curve_of.empty()) return {};
  std::ostringstream h;
  h << "<h2>Typical stress-strain curves</h2>\n";
  for (const auto& [job, figure] : curve_of) {
    const auto& [stem, breaks] = figure;
    h << "<figure><a href=\"figures/" << stem << ".svg\"><img src=\"figures/" << stem << ".png\" alt=\"curve job " << job
      << "\"></a><figcaption>Job " << job << ": the replica nearest the median strength"
      << (breaks ? ", with the bridge breaks by mode (tensile, shear; Eq. 7) cumulated from the start on the right "
                   "axis, their totals in the key"
                 : ", no bridge break in the curve")
      << " (Figs. 3a, 4a, 5a). Data: <a href=\"data/" << stem << ".csv\">" << stem << ".csv</a>";
    if (breaks)
      h << " (breaks per curve interval), <a href=\"data/" << stem << "-breaks.csv\">" << stem
        << "-breaks.csv</a> (cumulated)";
    h << ".</figcaption></figure>\n";
  }
  return h.str();
}

}  // namespace powdem::client::report
