#pragma once
// Internals of `powdem report` (docs/REPORTS.md) shared by its sections: quoting and number
// formatting, writing files, running gnuplot, and the context every section writes into.
// report.cpp puts the sections together; each section is one file:
//   report_weibull.cpp  Weibull plots (Fig. 6) and weibull-points.csv
//   report_curves.cpp   typical stress-strain curves (Figs. 3a, 4a, 5a)
//   report_sections.cpp sections of the typical replica coloured by coordination (Figs. 3b, 4b, 5b)
//   report_scaling.cpp  sigma_0 against particle size (Fig. 7) and size-scaling.csv
//   report_compact.cpp  closed-die compaction (Section 5) and data/compaction.csv
//   report_html.cpp     the conditions table (jobs.csv) and index.html
#include <filesystem>
#include <map>
#include <string>
#include <vector>
#include <nlohmann/json.hpp>
#include "db_read.hpp"
#include "report.hpp"
#include "report_data.hpp"

namespace powdem::client::report {

namespace fs = std::filesystem;

std::string sh_quote(const std::string& s);
std::string gp_quote(const std::string& s);  // a gnuplot string literal
std::string html(const std::string& s);      // HTML-escaped text
// Shortest text that reads back as the same double; empty for NaN (CSV).
std::string exact(double v);
double num(const nlohmann::json& v);  // NaN unless a number
std::string fmt(double v, const char* f, double scale = 1.0);  // "-" for NaN
std::string csv_text(const std::string& s);
void write_text(const fs::path& p, const std::string& text);
std::string counts_text(const std::map<std::string, int>& m);
std::string counts_text(const std::map<long long, int>& m);

extern const char* const kColours[8];

// "bond state, D nm, mu = ..., other swept values".
std::string condition_label(const JobData& d, const nlohmann::json& swept);

// Where the sections write: out/ (CSVs, index.html), out/figures/, out/data/; the paths of
// the figures written (index.html is put first at the end) and the warnings shown.
struct Context {
  fs::path out, fig, dat;
  std::string gnuplot;
  std::vector<std::string> written;
  std::vector<std::string> warnings;
  // Runs one gnuplot script writing fig/STEM.png (pngcairo) and fig/STEM.svg and records the
  // PNG in `written`.
  void plot(const std::string& stem, const std::string& body, int width = 640, int height = 440);
};

// The sections. Each writes its figures and CSVs and returns its HTML ("" when it has
// nothing to show).
std::string weibull_section(const std::vector<JobData>& data, Context& c);
std::string curves_section(DbReader& db, const std::vector<JobData>& data, Context& c);
std::string sections_section(DbReader& db, const std::vector<JobData>& data, Context& c);
std::string scaling_section(const std::vector<JobData>& data, const std::vector<ReportJob>& jobs, Context& c);
std::string compaction_section(DbReader& db, const std::vector<long long>& jobs, Context& c);
std::string conditions_section(const std::vector<JobData>& data, const std::vector<ReportJob>& jobs, Context& c);
// index.html: the sections in order, figures referenced relatively.
void write_index(const std::string& db_file, const std::string& title, std::size_t job_count,
                 const std::string& conditions, const std::string& scaling, const std::string& weibull,
                 const std::string& curves, const std::string& compaction, Context& c);

}  // namespace powdem::client::report
