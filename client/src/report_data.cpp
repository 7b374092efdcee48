#include "report_data.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <numeric>
#include "client.hpp"

namespace powdem::client {

using nlohmann::json;

namespace {
double as_double(const json& v) { return v.is_number() ? v.get<double>() : std::numeric_limits<double>::quiet_NaN(); }
std::string num(const json& v, const char* fmt, double scale = 1.0) {
  if (!v.is_number()) return "-";
  char b[64];
  std::snprintf(b, sizeof b, fmt, v.get<double>() * scale);
  return b;
}
std::string text(const json& v) { return v.is_string() ? v.get<std::string>() : v.is_null() ? "-" : v.dump(); }
}  // namespace

bool pascal_column(const std::string& name) {
  return name == "strength" || name == "rumpf" || name.rfind("stress", 0) == 0 || name.rfind("pressure", 0) == 0;
}

std::string results_table(const json& reply) {
  std::vector<std::string> names = {"index", "seed", "state", "attempts", "worker"};
  for (const auto& col : reply.value("columns", json::array())) names.push_back(col.get<std::string>());
  names.push_back("wall_time");
  std::vector<std::vector<std::string>> rows;
  for (const auto& x : reply["replicas"]) {
    std::vector<std::string> row;
    for (const auto& n : names) {
      const json v = x.value(n, json());
      if (v.is_number() && pascal_column(n)) row.push_back(num(v, "%.4g", 1e-6));  // MPa
      else row.push_back(v.is_number_float() ? num(v, n == "wall_time" ? "%.2f" : "%.4g") : text(v));
    }
    rows.push_back(std::move(row));
  }
  std::vector<std::string> header;
  for (const auto& n : names) {
    std::string h = n;
    for (auto& ch : h) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    if (pascal_column(n)) h += "_MPa";
    header.push_back(h);
  }
  std::vector<std::size_t> width(names.size());
  for (std::size_t k = 0; k < names.size(); ++k) {
    width[k] = header[k].size();
    for (const auto& row : rows) width[k] = std::max(width[k], row[k].size());
  }
  std::string out;
  auto line = [&](const std::vector<std::string>& cells, const std::string& last) {
    for (std::size_t k = 0; k < cells.size(); ++k) out += cells[k] + std::string(width[k] + 1 - cells[k].size(), ' ');
    out += last + "\n";
  };
  line(header, "ERROR");
  std::size_t i = 0;
  for (const auto& x : reply["replicas"]) line(rows[i++], x["error"].is_string() ? x["error"].get<std::string>() : "");
  return out;
}

JobData load_job(DbReader& db, long long job) {
  JobData d;
  d.job = job;
  d.info = db.job(job);
  d.replicas = db.replicas(job);
  const json& spec = d.info["spec"];
  d.mu = spec.is_object() && spec.contains("material") ? spec["material"].value("mu", 0.5) : 0.5;
  d.excluded = {{"failed", 0}, {"not_quasi_static", 0}, {"cancelled", 0}, {"unfinished", 0}};
  // A test without a strength column (compact): a finished replica without a strength is not
  // a failure of it.
  bool has_strength = false;
  for (const auto& c : db.results(job).value("columns", json::array())) has_strength |= c == "strength";
  std::vector<std::pair<double, long long>> used;
  double sum_D = 0, sum_Z = 0, sum_rumpf = 0;
  int n_rumpf = 0;
  for (const auto& r : d.replicas) {
    const std::string state = r["state"];
    if (state == "done") d.wall_time += std::isfinite(as_double(r["wall_time"])) ? as_double(r["wall_time"]) : 0.0;
    if (state == "failed") ++d.excluded["failed"];
    else if (state == "cancelled") ++d.excluded["cancelled"];
    else if (state != "done") ++d.excluded["unfinished"];
    else if (r["quasi_static"] == false) ++d.excluded["not_quasi_static"];
    else if (!r["strength"].is_number()) d.excluded["failed"] += has_strength ? 1 : 0;
    else {
      used.emplace_back(r["strength"].get<double>(), r["index"].get<long long>());
      sum_D += as_double(r["D"]);
      sum_Z += as_double(r["Z"]);
      if (r["rumpf"].is_number()) sum_rumpf += r["rumpf"].get<double>(), ++n_rumpf;
      ++d.behaviours[r["behaviour"].is_string() ? r["behaviour"].get<std::string>() : "unknown"];
      if (r["fragments"].is_number_integer()) ++d.fragments[r["fragments"].get<long long>()];
    }
  }
  std::sort(used.begin(), used.end());
  for (const auto& [s, i] : used) d.strengths.push_back(s), d.used_index.push_back(i);
  const double n = static_cast<double>(used.size());
  d.mean_D = used.empty() ? std::nan("") : sum_D / n;
  d.mean_Z = used.empty() ? std::nan("") : sum_Z / n;
  d.mean_rumpf = n_rumpf > 0 ? sum_rumpf / n_rumpf : std::nan("");
  if (!used.empty()) {
    // Nearest the median: the middle one (the lower middle for an even count).
    d.median_index = used[(used.size() - 1) / 2].second;
  }
  try {
    d.analysis = analysis::analyse_weibull(d.strengths);
    d.weibull = json{{"job", job}};
    d.weibull.update(io::weibull_json(*d.analysis, d.excluded));
  } catch (const std::invalid_argument& e) {
    d.no_fit = "job " + std::to_string(job) + ": no Weibull fit for " + std::to_string(used.size()) +
               " usable replicas: " + e.what();
  }
  return d;
}

int cmd_db_query(const std::string& command, const std::string& db_file, long long job, const std::string& out_dir,
                 bool json_out) {
  DbReader db(db_file);
  if (command == "results") {
    // The columns of the job's test view, as the coordinator's `results` gives them.
    const json r = db.results(job);
    if (json_out) return std::cout << r["replicas"].dump(2) << "\n", kOk;
    std::cout << results_table(r);
    return kOk;
  }
  if (command == "weibull") {
    const JobData d = load_job(db, job);
    // A test whose finished replicas carry no strength (finished_replicas has NULL there,
    // e.g. compact): refused as the coordinator's weibull does, not as "not ready".
    bool done = false, any_strength = false;
    for (const auto& r : d.replicas) {
      done |= r["state"] == "done";
      any_strength |= r["strength"].is_number();
    }
    if (done && !any_strength)
      throw ClientError(kError, "job " + std::to_string(job) + ": test '" + d.info.value("test", std::string("?")) +
                                    "' declares no scalar strength (no finished replica has one): no Weibull fit");
    if (!d.analysis) throw ClientError(kNotReady, d.no_fit);
    if (json_out) std::cout << d.weibull.dump(2) << "\n";
    else std::cout << "job " << job << ": " << io::weibull_json_text(d.weibull) << "\n";
    return kOk;
  }
  if (command == "curves") {
    db.job(job);
    std::filesystem::create_directories(out_dir);
    json written = json::array();
    for (const auto& x : db.curves(job)) {
      char name[64];
      std::snprintf(name, sizeof name, "replica-%04lld.csv", x["index"].get<long long>());
      const auto path = (std::filesystem::path(out_dir) / name).string();
      std::ofstream out(path);
      if (!(out << x["csv"].get<std::string>())) throw ClientError(kError, path + ": cannot write");
      written.push_back(path);
    }
    if (json_out) std::cout << json{{"job", job}, {"files", written}}.dump(2) << "\n";
    else std::printf("%zu curves written to %s\n", written.size(), out_dir.c_str());
    return kOk;
  }
  return kUsage;
}

}  // namespace powdem::client
