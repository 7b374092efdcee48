#include "report_data.hpp"

#include <algorithm>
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

JobData load_job(DbReader& db, long long job) {
  JobData d;
  d.job = job;
  d.info = db.job(job);
  d.replicas = db.replicas(job);
  const json& spec = d.info["spec"];
  d.mu = spec.is_object() && spec.contains("material") ? spec["material"].value("mu", 0.5) : 0.5;
  d.excluded = {{"failed", 0}, {"not_quasi_static", 0}, {"cancelled", 0}, {"unfinished", 0}};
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
    else if (!r["strength"].is_number()) ++d.excluded["failed"];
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
    db.job(job);  // not found -> exit 4
    const json r = db.replicas(job);
    if (json_out) return std::cout << r.dump(2) << "\n", kOk;
    std::printf("%-5s %-20s %-9s %-13s %-8s %-10s %-4s %-6s %-6s %-4s %-8s %s\n", "INDEX", "SEED", "STATE",
                "STRENGTH_MPA", "STRAIN", "BEHAVIOUR", "FRAG", "D", "Z", "QS", "WALL_S", "ERROR");
    for (const auto& x : r)
      std::printf("%-5lld %-20s %-9s %-13s %-8s %-10s %-4s %-6s %-6s %-4s %-8s %s\n", x["index"].get<long long>(),
                  text(x["seed"]).c_str(), x["state"].get<std::string>().c_str(),
                  num(x["strength"], "%.4g", 1e-6).c_str(), num(x["strain_at_strength"], "%.4f").c_str(),
                  text(x["behaviour"]).c_str(), text(x["fragments"]).c_str(), num(x["D"], "%.3f").c_str(),
                  num(x["Z"], "%.2f").c_str(), x["quasi_static"].is_boolean() ? (x["quasi_static"] == true ? "yes" : "no") : "-",
                  num(x["wall_time"], "%.2f").c_str(), x["error"].is_string() ? x["error"].get<std::string>().c_str() : "");
    return kOk;
  }
  if (command == "weibull") {
    const JobData d = load_job(db, job);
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
