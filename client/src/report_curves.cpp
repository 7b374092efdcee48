// `powdem report`: the typical stress-strain curve of each job (the paper's Figs. 3a, 4a,
// 5a), the replica nearest the median strength, with the bridge breaks by mode for
// aggregates.
#include <map>
#include <sstream>
#include "powdem/io/curve_csv.hpp"
#include "report_common.hpp"

namespace powdem::client::report {

using nlohmann::json;

std::string curves_section(DbReader& db, const std::vector<JobData>& data, Context& c) {
  const fs::path& dat = c.dat;
  std::map<long long, std::string> curve_of;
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
    std::ostringstream body;
    body << "set datafile separator ','\nset title "
         << gp_quote("job " + std::to_string(d.job) + ", replica " + std::to_string(d.median_index) +
                     " (nearest the median strength, " +
                     fmt(d.strengths[(d.strengths.size() - 1) / 2], "%.3g", 1e-6) + " MPa)")
         << " noenhanced\nset xlabel 'axial strain'\nset ylabel 'stress (MPa)'\nset grid\nset key top right\n"
         << "set ytics nomirror\n";
    if (breaks) body << "set y2label 'bridge breaks per curve interval'\nset y2tics\nset y2range [0:*]\n";
    body << "plot '../data/" << stem << ".csv' skip 1 using " << col("strain") << ":($" << col("stress")
         << "*1e-6) with lines lw 2 lc rgb '#1f4e9c' title 'stress'";
    if (breaks)
      body << ", \\\n     '' skip 1 using " << col("strain") << ":" << col("breaks_tensile")
           << " axes x1y2 with impulses lw 2 lc rgb '#c0504d' title 'tensile breaks', \\\n     '' skip 1 using ($"
           << col("strain") << "):($" << col("breaks_shear") << " > 0 ? $" << col("breaks_shear") << " : NaN)"
           << " axes x1y2 with points pt 2 ps 0.6 lc rgb '#4f8a3a' title 'shear breaks'";
    c.plot(stem, body.str());
    curve_of[d.job] = stem;
  }
  if (curve_of.empty()) return {};
  std::ostringstream h;
  h << "<h2>Typical stress-strain curves</h2>\n";
  for (const auto& [job, stem] : curve_of)
    h << "<figure><a href=\"figures/" << stem << ".svg\"><img src=\"figures/" << stem << ".png\" alt=\"curve job " << job
      << "\"></a><figcaption>Job " << job << ": the replica nearest the median strength; bridge breaks by mode on the "
      << "right axis (aggregates; Figs. 3a, 4a, 5a). Data: <a href=\"data/" << stem << ".csv\">" << stem
      << ".csv</a>.</figcaption></figure>\n";
  return h.str();
}

}  // namespace powdem::client::report
