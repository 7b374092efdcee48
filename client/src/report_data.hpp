#pragma once
// One job's numbers for `weibull --db`, `report` and `study status`: which replicas are used
// (finished and quasi-static), which are excluded and why, the Weibull analysis
// (analysis::analyse_weibull through io::weibull_json) and the per-job means.
#include <map>
#include <optional>
#include <string>
#include <vector>
#include <nlohmann/json.hpp>
#include "db_read.hpp"
#include "powdem/analysis/weibull_analysis.hpp"
#include "powdem/io/weibull_json.hpp"

namespace powdem::client {

struct JobData {
  long long job = 0;
  nlohmann::json info;      // DbReader::job
  nlohmann::json replicas;  // DbReader::replicas
  std::vector<double> strengths;      // used replicas, ascending, Pa
  std::vector<long long> used_index;  // their indices, in the same order
  io::WeibullExclusions excluded;     // failed, not_quasi_static, cancelled, unfinished
  std::optional<analysis::WeibullAnalysis> analysis;  // absent below 2 used replicas
  std::string no_fit;                                 // why there is no analysis
  nlohmann::json weibull;  // {job, ...weibull_json} or null
  double mu = 0;           // spec material.mu
  double mean_D = 0, mean_Z = 0, mean_rumpf = 0;  // over used replicas (mean_rumpf NaN if none)
  double wall_time = 0;                           // all finished replicas, s
  std::map<std::string, int> behaviours;          // used replicas by class
  std::map<long long, int> fragments;             // used replicas by fragment count
  long long median_index = -1;                    // used replica nearest the median strength
};

JobData load_job(DbReader& db, long long job);

// A headline column in Pa (JSON and the database keep Pa; text tables show MPa): the
// strength, the Rumpf estimate, and every stress_* or pressure* column.
bool pascal_column(const std::string& name);

// The text table of `powdem results` from a reply {columns, replicas} (DbReader::results, or
// the coordinator's answer): the common columns, the test view's columns in its order, the
// error; numbers %.4g (stresses in MPa, header NAME_MPa), wall time %.2f.
std::string results_table(const nlohmann::json& reply);

// `results|weibull|curves JOB --db FILE`.
int cmd_db_query(const std::string& command, const std::string& db_file, long long job,
                 const std::string& out_dir, bool json_out);

}  // namespace powdem::client
