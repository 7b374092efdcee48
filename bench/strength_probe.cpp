// Re-analyse stored crushing curves with other drop-detector options (docs/ANALYSIS.md):
//   powdem-strength-probe [--burst] [--rel 0.03] [--noise 6] [--burst-factor 3]
//                         [--min-burst 1] [--window 0.005] curve.csv...
// prints, per file, the strength, its strain, whether a drop was found and the breaks in
// the drop window. Used to judge how robust a strength definition is on real curves.
#include <cstdio>
#include <string>
#include <vector>
#include <CLI/CLI.hpp>
#include "powdem/analysis/strength.hpp"
#include "powdem/io/curve_csv.hpp"

int main(int argc, char** argv) {
  CLI::App app{"re-analyse crushing curves with other drop-detector options"};
  powdem::analysis::DropDetectorOptions o;
  std::vector<std::string> files;
  app.add_flag("--burst", o.require_break_burst, "require a burst of bond breaks at the drop");
  app.add_option("--rel", o.rel_threshold, "relative drop threshold")->capture_default_str();
  app.add_option("--noise", o.noise_factor, "drop in noise deviations")->capture_default_str();
  app.add_option("--burst-factor", o.burst_factor, "burst: breaks above this x the mean rate")->capture_default_str();
  app.add_option("--min-burst", o.min_burst_breaks, "burst: at least this many breaks")->capture_default_str();
  app.add_option("--window", o.burst_strain_window, "burst window half-width in strain")->capture_default_str();
  app.add_option("files", files, "curve.csv files")->required();
  CLI11_PARSE(app, argc, argv);
  for (const auto& f : files) {
    try {
      const auto t = powdem::io::read_curve_csv(f);
      const auto& strain = t.columns[t.index_of("strain")];
      const auto& stress = t.columns[t.index_of("stress")];
      std::vector<double> breaks(strain.size(), 0.0);
      if (t.has("breaks_tensile") && t.has("breaks_shear")) {
        const auto& bt = t.columns[t.index_of("breaks_tensile")];
        const auto& bs = t.columns[t.index_of("breaks_shear")];
        for (std::size_t i = 0; i < breaks.size(); ++i) breaks[i] = bt[i] + bs[i];
      }
      const auto r = powdem::analysis::analyse_strength(strain, stress, breaks, o);
      std::printf("%s strength %.4g MPa at %.4f drop %d breaks_in_window %.0f max %.4g at %.4f\n", f.c_str(),
                  r.strength * 1e-6, r.strength_strain, int(r.drop_found), r.breaks_in_window, r.max_stress * 1e-6,
                  r.strain_at_max);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", f.c_str(), e.what());
      return 1;
    }
  }
}
