// powdem: the command-line client. Exit codes are listed in client.hpp and docs/SERVICE.md.
#include <cstdlib>
#include <iostream>
#include <CLI/CLI.hpp>
#include "client.hpp"
#include "powdem/proto/envelope.hpp"
#include "report.hpp"
#include "report_data.hpp"
#include "sim.hpp"
#include "study.hpp"

namespace {
// The last word on any error: never throws (an error text may hold any bytes of a bad input
// file; as JSON, ill-formed UTF-8 becomes U+FFFD instead of a type_error that would escape
// this catch block and abort the client).
int report_error(const std::string& what, int code, bool json_out) noexcept {
  try {
    const std::string text = powdem::proto::valid_utf8(what);
    if (json_out)
      std::cout << nlohmann::json{{"error", text}, {"exit", code}}.dump(-1, ' ', false,
                                                                       nlohmann::json::error_handler_t::replace)
                << "\n";
    std::cerr << "powdem: " << text << "\n";
  } catch (...) {
  }
  return code;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace powdem::client;
  CLI::App app{"powdem: submit crushing jobs to a powdem coordinator and read their results.\n"
               "Exit codes: 0 ok, 1 error, 2 usage, 3 spec refused, 4 no such job, 5 coordinator\n"
               "unreachable, 6 job finished with failed replicas, 7 job cancelled, 8 not enough results."};
  app.require_subcommand(1);
  app.fallthrough();
  ConnectionOptions co;
  if (const char* env = std::getenv("POWDEM_SERVER")) co.server = env;
  if (const char* env = std::getenv("POWDEM_KEY")) co.key_file = env;
  if (const char* env = std::getenv("POWDEM_SERVER_KEY")) co.server_key_file = env;
  bool json_out = false;
  app.add_option("--server", co.server, "coordinator endpoint (or POWDEM_SERVER)")->capture_default_str();
  app.add_flag("--json", json_out, "machine-readable output");
  app.add_option("--timeout-ms", co.timeout_ms, "how long to wait for an answer")->capture_default_str();
  app.add_option("--key", co.key_file, "own CURVE key pair (or POWDEM_KEY)");
  app.add_option("--server-key", co.server_key_file, "coordinator's public key (or POWDEM_SERVER_KEY)");

  std::string spec_file, out_dir, sample;
  long long job = 0;
  double timeout_s = 0;
  int threads = 1;
  long long replica = 0;
  RunOptions run;

  auto* submit = app.add_subcommand("submit", "submit a job spec; prints the job id");
  submit->add_option("SPEC", spec_file, "job spec (JSON, schemas/job.schema.json)")->required();
  bool dry_run = false;
  submit->add_flag("--dry-run", dry_run, "print the estimated cost of a replica (steps, memory, wall time); submit nothing");
  auto* status = app.add_subcommand("status", "status of one job, or of the queue");
  auto* status_job = status->add_option("JOB", job, "job id");
  auto* wait = app.add_subcommand("wait", "wait until a job ends (progress bar on a terminal)");
  wait->add_option("JOB", job, "job id")->required();
  wait->add_option("--timeout", timeout_s, "give up after this many seconds (0 = never)");
  app.add_subcommand("jobs", "list jobs");
  app.add_subcommand("workers", "list connected workers");
  auto* results = app.add_subcommand("results", "replicas of a job with their strengths");
  results->add_option("JOB", job, "job id")->required();
  auto* weibull = app.add_subcommand("weibull", "Weibull fit of a job's strengths (Eq. 9-10)");
  weibull->add_option("JOB", job, "job id")->required();
  auto* curves = app.add_subcommand("curves", "write the stress-strain curves of a job");
  curves->add_option("JOB", job, "job id")->required();
  curves->add_option("--out", out_dir, "output folder")->required();
  auto* cancel = app.add_subcommand("cancel", "cancel a job");
  cancel->add_option("JOB", job, "job id")->required();
  auto* run_cmd = app.add_subcommand("run", "run a job on a private local pool (coordinator + N workers)");
  run_cmd->add_option("SPEC", run.spec_file, "job spec (JSON)")->required();
  run_cmd->add_option("--workers", run.workers, "local worker processes")->capture_default_str()->check(CLI::Range(1, 256));
  run_cmd->add_option("--threads", run.threads, "OpenMP threads per worker")->capture_default_str()->check(CLI::Range(1, 1024));
  run_cmd->add_option("--db", run.db, "database file")->capture_default_str();
  run_cmd->add_option("--out", run.out_dir, "results folder (default ./powdem-job-ID)");
  auto* sim = app.add_subcommand("sim", "run one replica in this process (no coordinator)");
  sim->add_option("SPEC", spec_file, "job spec (JSON)")->required();
  sim->add_option("--out", out_dir, "write result.json, curve.csv and snapshots here");
  sim->add_option("--sample", sample, "crush the particles of this x y z r file");
  sim->add_option("--threads", threads, "OpenMP threads")->capture_default_str();
  sim->add_option("--replica", replica, "replica index whose seed to use")->capture_default_str();
  SimOptions sim_options;
  sim->add_option("--checkpoint-every", sim_options.checkpoint_every,
                  "write OUT/checkpoint.bin at this wall-time interval (seconds)");
  sim->add_flag("--resume", sim_options.resume, "continue from OUT/checkpoint.bin");
  std::string db_file;  // results|weibull|curves --db: read the database file, no coordinator
  for (auto* sc : {results, weibull, curves}) sc->add_option("--db", db_file, "read this database file directly (read-only)");
  ReportCli report_cli;
  add_report_commands(app, report_cli);
  // The coordinator's side of studies (docs/SERVICE.md, Studies), added to the `study`
  // command that report_cli.cpp defines: submit, list, and status without --db.
  auto* study_cmd = app.get_subcommand("study");
  std::string study_file;
  auto* study_submit = study_cmd->add_subcommand("submit", "submit a study to the coordinator: one job per point");
  study_submit->add_option("STUDY", study_file, "study file (JSON, schemas/study.schema.json)")->required();
  auto* study_list = study_cmd->add_subcommand("list", "studies of the coordinator (or of a database file: --db)");
  std::string study_db;
  study_list->add_option("--db", study_db, "read this database file directly (read-only)");
  auto* keygen = app.add_subcommand("keygen", "generate a CURVE key pair NAME.key / NAME.pub");
  keygen->add_option("NAME", out_dir, "path without extension")->required();
  bool keygen_force = false;
  keygen->add_flag("--force", keygen_force, "replace an existing NAME.key / NAME.pub (refused without it)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kOk : kUsage;
  }
  try {
    const std::string name = app.get_subcommands().front()->get_name();
    if (name == "keygen") return cmd_keygen(out_dir, keygen_force);
    if (name == "run") return cmd_run(run);
    if (name == "study" && (study_submit->parsed() || (study_list->parsed() && study_db.empty()) ||
                            (report_cli.study_status->parsed() && report_cli.study_status->get_option("--db")->count() == 0))) {
      Connection c(co);
      if (study_submit->parsed()) return cmd_study_submit(c, study_file, json_out);
      if (study_list->parsed()) return cmd_study_list(&c, {}, json_out);
      return cmd_study_status(c, report_cli.study_id, json_out);
    }
    if (name == "study" && study_list->parsed()) return cmd_study_list(nullptr, study_db, json_out);
    if (name == "report" || name == "study") return run_report_command(name, report_cli, json_out);
    if (!db_file.empty()) return cmd_db_query(name, db_file, job, out_dir, json_out);
    if (name == "sim") {
      sim_options.spec_file = spec_file;
      sim_options.out_dir = out_dir;
      sim_options.sample = sample;
      sim_options.threads = threads;
      sim_options.replica = replica;
      return cmd_sim(sim_options);
    }
    if (name == "submit" && dry_run) return cmd_submit_dry_run(spec_file, json_out);
    Connection c(co);
    if (name == "submit") return cmd_submit(c, spec_file, json_out);
    if (name == "status") return cmd_status(c, status_job->count() ? std::optional<long long>(job) : std::nullopt, json_out);
    if (name == "wait") return cmd_wait(c, job, json_out, timeout_s);
    if (name == "jobs") return cmd_jobs(c, json_out);
    if (name == "workers") return cmd_workers(c, json_out);
    if (name == "results") return cmd_results(c, job, json_out);
    if (name == "weibull") return cmd_weibull(c, job, json_out);
    if (name == "curves") return cmd_curves(c, job, out_dir, json_out);
    if (name == "cancel") return cmd_cancel(c, job, json_out);
    return kUsage;
  } catch (const ClientError& e) {
    return report_error(e.what(), e.code, json_out);
  } catch (const std::exception& e) {
    return report_error(e.what(), kError, json_out);
  } catch (...) {
    return report_error("unknown error", kError, json_out);
  }
}
