// The command line of `powdem report` and `powdem study run|status` (docs/REPORTS.md).
#include <cstdio>
#include <iostream>
#include "client.hpp"
#include "db_read.hpp"
#include "report.hpp"
#include "study.hpp"

namespace powdem::client {

using nlohmann::json;

void add_report_commands(CLI::App& app, ReportCli& cli) {
  cli.report = app.add_subcommand("report", "HTML report with Weibull, size-scaling and curve figures of jobs or a study");
  cli.report->add_option("JOB", cli.jobs, "job ids (default: every job in the database)");
  cli.report->add_option("--study", cli.study, "the jobs of this study (id, name or study file)");
  cli.report->add_option("--db", cli.db, "database file, read-only")->capture_default_str();
  cli.report->add_option("--out", cli.out, "output folder")->capture_default_str();
  cli.report->add_option("--gnuplot", cli.gnuplot, "gnuplot program")->capture_default_str();
  cli.study_cmd = app.add_subcommand("study", "parameter studies (schemas/study.schema.json)");
  cli.study_cmd->require_subcommand(1);
  cli.study_run = cli.study_cmd->add_subcommand("run", "run every point of a study on a local pool");
  cli.study_run->add_option("STUDY", cli.study_file, "study file (JSON)")->required();
  cli.study_run->add_option("--workers", cli.workers, "local worker processes")->capture_default_str()->check(CLI::Range(1, 256));
  cli.study_run->add_option("--threads", cli.threads, "OpenMP threads per worker")->capture_default_str()->check(CLI::Range(1, 1024));
  cli.study_run->add_option("--db", cli.db, "database file (the study record is FILE.studies.json)")->capture_default_str();
  cli.study_status = cli.study_cmd->add_subcommand("status", "per-point Weibull numbers and size-scaling fits of a study");
  cli.study_status->add_option("ID", cli.study_id, "study id, name or study file")->required();
  cli.study_status->add_option("--db", cli.db, "database file")->capture_default_str();
}

int run_report_command(const std::string& name, ReportCli& cli, bool json_out) {
  if (name == "study") {
    if (cli.study_run->parsed()) return cmd_study_run(cli.study_file, cli.db, cli.workers, cli.threads, json_out);
    return cmd_study_status(cli.study_id, cli.db, json_out);
  }
  std::vector<ReportJob> jobs;
  std::string title = "powdem report";
  if (!cli.study.empty()) {
    const json record = find_study_record(cli.db, cli.study);
    title = "powdem study " + std::to_string(record["study"].get<long long>()) + ": " + record["name"].get<std::string>();
    for (const auto& p : record["points"]) jobs.push_back({p["job"].get<long long>(), p["values"]});
  } else if (!cli.jobs.empty()) {
    for (long long j : cli.jobs) jobs.push_back({j, nullptr});
  } else {
    DbReader db(cli.db);
    for (long long j : db.job_ids()) jobs.push_back({j, nullptr});
  }
  const auto files = write_report(cli.db, jobs, title, cli.out, cli.gnuplot);
  if (json_out) std::cout << json{{"index", files.front()}, {"files", files}, {"out", cli.out}}.dump(2) << "\n";
  else std::printf("report: %s (%zu figures)\n", files.front().c_str(), files.size() - 1);
  return kOk;
}

}  // namespace powdem::client
