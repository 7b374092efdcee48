#pragma once
// `powdem report` and `powdem study` (docs/REPORTS.md): an HTML report with gnuplot figures
// and CSVs of a database file's jobs, and parameter studies run on the local pool.
#include <string>
#include <vector>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace powdem::client {

struct ReportCli {
  std::vector<long long> jobs;
  std::string study, db = "powdem.db", out = "powdem-report";
  // study
  std::string study_file, study_id;
  int workers = 2, threads = 1;
  std::string gnuplot = "gnuplot";
  CLI::App* report = nullptr;
  CLI::App* study_cmd = nullptr;
  CLI::App* study_run = nullptr;
  CLI::App* study_status = nullptr;
};

// Adds the `report` and `study run|status` subcommands.
void add_report_commands(CLI::App& app, ReportCli& cli);
// Runs them when `name` is one of them; returns the exit code.
int run_report_command(const std::string& name, ReportCli& cli, bool json_out);

struct ReportGroupKey;
// The report itself: jobs (with, for a study, the swept values of each job and the grouping
// of the size-scaling fits) -> files in out_dir. Returns the paths written.
struct ReportJob {
  long long job;
  nlohmann::json swept;  // {"diameter": ..., "bond_state": ..., ...} or null
};
std::vector<std::string> write_report(const std::string& db_file, const std::vector<ReportJob>& jobs,
                                      const std::string& title, const std::string& out_dir,
                                      const std::string& gnuplot = "gnuplot");

}  // namespace powdem::client
