// `powdem report`: plane sections of the typical replica of each crushing job (the paper's
// Figs. 3b, 4b, 5b: sections through the loading axis, particles coloured by coordination),
// at the start and at the end of the test, drawn by gnuplot from the disks result.json
// stores (crush.sections, docs/FORMATS.md).
#include <cmath>
#include <sstream>
#include "report_common.hpp"

namespace powdem::client::report {

using nlohmann::json;

std::string sections_section(DbReader& db, const std::vector<JobData>& data, Context& c) {
  std::ostringstream h;
  int shown = 0;
  for (const JobData& d : data) {
    if (d.median_index < 0) continue;
    const json sections = db.sections(d.job, d.median_index);
    if (sections.empty()) continue;
    // One frame for every panel of the job (the sample's extent at the start and at the end),
    // in nm, so that the panels compare at a glance.
    double extent = 0, zmax = 12;
    for (const auto& s : sections)
      for (const auto& k : s["disks"]) {
        extent = std::max({extent, std::abs(k[0].get<double>()) + k[2].get<double>(),
                           std::abs(k[1].get<double>()) + k[2].get<double>()});
        zmax = std::max(zmax, k[3].get<double>());
      }
    if (!(extent > 0)) continue;
    const std::string stem = "sections-job" + std::to_string(d.job);
    std::ostringstream body;
    body << "set datafile separator ','\n"
         << "set multiplot layout 1," << sections.size() << " title "
         << gp_quote("job " + std::to_string(d.job) + ", replica " + std::to_string(d.median_index) +
                     ": section through the loading axis, coloured by coordination Z")
         << " noenhanced\n"
         << "set size ratio -1\nunset key\nset xrange [" << -1.05 * extent * 1e9 << ":" << 1.05 * extent * 1e9 << "]\n"
         << "set yrange [" << -1.05 * extent * 1e9 << ":" << 1.05 * extent * 1e9 << "]\n"
         << "set xlabel 'y (nm)'\nset ylabel 'z (nm), loading axis'\n"
         << "set cbrange [0:" << zmax << "]\nset cblabel 'Z'\n"
         // viridis (the colour map of the PNG sections, io/section_png.hpp)
         << "set palette defined (0 '#440154', 1 '#482878', 2 '#3e4989', 3 '#31688e', 4 '#26828e', 5 '#1f9e89', "
            "6 '#35b779', 7 '#6ece58', 8 '#b5de2b', 9 '#fde725')\n"
         << "set style fill solid 1.0 border lc rgb '#303030'\n";
    for (const auto& s : sections) {
      const std::string label = s.value("label", std::string("section"));
      const std::string file = stem + "-" + label + ".csv";
      std::ostringstream csv;
      csv << "u_m,v_m,radius_m," << s.value("value", std::string("value")) << "\n";
      for (const auto& disk : s["disks"])
        csv << exact(disk[0].get<double>()) << "," << exact(disk[1].get<double>()) << "," << exact(disk[2].get<double>())
            << "," << exact(disk[3].get<double>()) << "\n";
      write_text(c.dat / file, csv.str());
      // A colour bar on every panel keeps the panels the same size.
      body << "set title " << gp_quote(label + ", strain " + fmt(num(s["strain"]), "%.3g") + ", " +
                                       std::to_string(s["disks"].size()) + " particles cut")
           << " noenhanced\n"
           << "plot '../data/" << file << "' skip 1 using ($1*1e9):($2*1e9):($3*1e9):4 with circles lc palette\n";
    }
    body << "unset multiplot\n";
    c.plot(stem, body.str(), 420 * int(sections.size()) + 80, 440);
    if (shown++ == 0) h << "<h2>Sections</h2>\n";
    h << "<figure><a href=\"figures/" << stem << ".svg\"><img src=\"figures/" << stem << ".png\" alt=\"sections job "
      << d.job << "\" style=\"width:" << 420 * sections.size() + 80 << "px\"></a><figcaption>Job " << d.job
      << ", the replica nearest the median strength: the particles cut by the plane through the loading axis (z, "
         "vertical) and the centroid, drawn at their cut radius, coloured by their coordination Z (contacts and intact "
         "bridges), at the start and at the end of the test (Figs. 3b, 4b, 5b). Data:";
    for (const auto& s : sections) {
      const std::string file = stem + "-" + s.value("label", std::string("section")) + ".csv";
      h << " <a href=\"data/" << file << "\">" << file << "</a>";
    }
    h << ".</figcaption></figure>\n";
  }
  return h.str();
}

}  // namespace powdem::client::report
