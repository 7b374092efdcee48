#pragma once
// Stress-strain plots with gnuplot (an external program, not a library: nothing to link,
// and the generated script stays beside the PNG for anyone who wants to restyle the plot).
#include <string>

namespace powdem::io {

struct CurvePlotOptions {
  std::string x_column = "strain";   // axial strain (-)
  std::string y_column = "stress";   // platen stress (Pa)
  std::string y2_column = "breaks";  // bond breaks per point on the second axis; "" or absent: none
  double y_scale = 1e-6;             // plotted stress = stress * y_scale
  std::string y_label = "stress (MPa)";
  std::string y2_label = "bond breaks per point";
  std::string terminal = "pngcairo"; // falls back to "png" if pngcairo is missing
  int width = 1000, height = 700;
  std::string gnuplot = "gnuplot";   // program name or path
};

// The gnuplot script text for the CSV (which must exist: its header names the columns).
std::string curve_plot_script(const std::string& csv_path, const std::string& png_path, const std::string& title,
                              const CurvePlotOptions& options = {});

// Writes png_path + ".gp" and runs gnuplot on it. Throws std::runtime_error naming the files
// if gnuplot is absent ("not found on PATH: install gnuplot-nox"), fails, or makes no PNG.
void write_curve_plot(const std::string& csv_path, const std::string& png_path, const std::string& title,
                      const CurvePlotOptions& options = {});

// True if `program` can be run (a PATH lookup through the shell).
bool gnuplot_available(const std::string& program = "gnuplot");

}  // namespace powdem::io
