// Query commands: text for people, --json for scripts.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <thread>
#include <vector>
#include <unistd.h>
#include "client.hpp"
#include "report_data.hpp"
#include "powdem/proto/limits.hpp"
#include "powdem/io/spec.hpp"
#include "powdem/io/cost_estimate.hpp"
#include "powdem/io/text_file.hpp"
#include "powdem/io/weibull_json.hpp"

namespace powdem::client {

using nlohmann::json;

namespace {
void print_json(const json& j) { std::cout << j.dump(2) << "\n"; }

std::string num(const json& v, const char* fmt = "%.4g") {
  if (!v.is_number()) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, fmt, v.get<double>());
  return buffer;
}

std::string text(const json& v) { return v.is_string() ? v.get<std::string>() : v.is_null() ? "-" : v.dump(); }

void print_job_line(const json& j) {
  std::printf("%-6lld %-10s %4lld/%-4lld done %3lld failed %3lld running  %s\n", j["job"].get<long long>(),
              j["state"].get<std::string>().c_str(), j["done"].get<long long>(), j["replicas"].get<long long>(),
              j["failed"].get<long long>(), j["running"].get<long long>(), j.value("name", "").c_str());
}

}  // namespace

void draw_progress(const json& s, bool tty) {
  const double p = s.value("progress", 0.0);
  if (tty) {
    const int width = 30, filled = static_cast<int>(p * width + 0.5);
    std::fprintf(stderr, "\r[%s%s] %5.1f%%  %lld/%lld done, %lld failed, %lld running ",
                 std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(), 100 * p,
                 s["done"].get<long long>(), s["replicas"].get<long long>(), s["failed"].get<long long>(),
                 s["running"].get<long long>());
  } else {
    std::fprintf(stderr, "job %lld: %s %.0f%% (%lld/%lld done, %lld failed)\n", s["job"].get<long long>(),
                 s["state"].get<std::string>().c_str(), 100 * p, s["done"].get<long long>(),
                 s["replicas"].get<long long>(), s["failed"].get<long long>());
  }
  std::fflush(stderr);
}

bool job_ended(const json& s) {
  const std::string state = s["state"];
  return state == "done" || state == "failed" || state == "cancelled";
}

int exit_for_state(const json& s) {
  const std::string state = s["state"];
  if (state == "cancelled") return kCancelled;
  if (state == "failed" || s["failed"].get<long long>() > 0) return kFailed;
  return kOk;
}

// The coordinator's `weibull` answer ({job, ...io::weibull_json}) as text: the same lines as
// `powdem weibull JOB --db FILE` (client/src/report_data.cpp), strengths in MPa.
std::string weibull_text(const json& w) {
  return "job " + std::to_string(w.value("job", 0LL)) + ": " + io::weibull_json_text(w);
}

json wait_for(Connection& c, long long job, bool draw, double timeout_s) {
  const bool tty = ::isatty(STDERR_FILENO);
  const auto start = std::chrono::steady_clock::now();
  std::string last_line;
  while (true) {
    json s = c.request("status", {{"job", job}});
    const std::string line = s["state"].get<std::string>() + std::to_string(s["done"].get<long long>()) +
                             "/" + std::to_string(s["failed"].get<long long>());
    if (draw && (tty || line != last_line)) draw_progress(s, tty);
    last_line = line;
    if (job_ended(s)) {
      if (draw && tty) std::fprintf(stderr, "\n");
      return s;
    }
    if (timeout_s > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > timeout_s)
      throw ClientError(kError, "job " + std::to_string(job) + " not finished after " + std::to_string(timeout_s) + " s");
    std::this_thread::sleep_for(std::chrono::milliseconds(tty ? 250 : 500));
  }
}

json read_spec_file(const std::string& file, const std::function<void(json&)>& edit) {
  json spec;
  try {
    spec = io::read_json_file(file);  // strict (io/json_text.hpp); its errors name the file
  } catch (const io::SpecError& e) {
    throw ClientError(kBadSpec, e.what());
  }
  if (edit) edit(spec);
  // Bounded keys and strings first (common/proto limits.hpp): no message echoes a huge field.
  if (const std::string e = proto::oversized_field(spec); !e.empty()) throw ClientError(kBadSpec, file + ": " + e);
  try {
    io::check_job_spec(spec);  // refuse bad input before it travels
  } catch (const io::SpecError& e) {
    throw ClientError(kBadSpec, file + ": " + e.what());
  }
  return spec;
}

int cmd_submit(Connection& c, const std::string& spec_file, bool json_out) {
  const json spec = read_spec_file(spec_file);
  const json r = c.request("submit", {{"spec", spec}});
  if (json_out) print_json({{"job", r["job"]}});
  else std::cout << r["job"].get<long long>() << "\n";
  return kOk;
}

// The replica's estimated cost (io/cost_estimate.hpp) without a coordinator: what powdemd
// would weigh against its budget at submit, and whether its default budget takes it.
int cmd_submit_dry_run(const std::string& spec_file, bool json_out) {
  const json spec = read_spec_file(spec_file);
  const io::CostEstimate e = io::estimate_cost(spec);
  const std::string refusal = io::budget_refusal(e, {io::kDefaultMaxParticleSteps, io::kDefaultMaxMemoryBytes});
  if (json_out) {
    json j = io::cost_json(e);
    j["default_budget"] = {{"max_particle_steps", io::kDefaultMaxParticleSteps},
                           {"max_memory_bytes", io::kDefaultMaxMemoryBytes},
                           {"fits", refusal.empty()},
                           {"refusal", refusal.empty() ? json(nullptr) : json(refusal)}};
    print_json(j);
  } else {
    std::cout << spec_file << ": " << io::cost_text(e)
              << (refusal.empty() ? std::string("within the default budget of powdemd (--max-particle-steps, --max-memory)\n")
                                  : "a powdemd with the default budget refuses it: " + refusal + "\n");
  }
  return kOk;
}

int cmd_status(Connection& c, std::optional<long long> job, bool json_out) {
  const json r = job ? c.request("status", {{"job", *job}}) : c.request("status");
  if (json_out) {
    print_json(r);
  } else if (job) {
    print_job_line(r);
    std::printf("progress %.1f%%", 100 * r.value("progress", 0.0));
    if (r["mean_strength"].is_number()) std::printf(", mean strength %s Pa", num(r["mean_strength"]).c_str());
    if (r["error"].is_string()) std::printf(", %s", r["error"].get<std::string>().c_str());
    std::printf("\n");
  } else {
    std::printf("%lld workers, %lld replicas queued, %zu active jobs\n", r["workers"].get<long long>(),
                r["queued"].get<long long>(), r["jobs"].size());
    for (const auto& j : r["jobs"]) print_job_line(j);
  }
  return kOk;
}

int cmd_wait(Connection& c, long long job, bool json_out, double timeout_s) {
  const json s = wait_for(c, job, !json_out, timeout_s);
  if (json_out) print_json(s);
  else print_job_line(s);
  return exit_for_state(s);
}

int cmd_jobs(Connection& c, bool json_out) {
  const json r = c.request("jobs");
  if (json_out) return print_json(r["jobs"]), kOk;
  std::printf("%-6s %-10s %-45s %s\n", "JOB", "STATE", "REPLICAS", "NAME");
  for (const auto& j : r["jobs"]) print_job_line(j);
  return kOk;
}

int cmd_workers(Connection& c, bool json_out) {
  const json r = c.request("workers");
  if (json_out) return print_json(r["workers"]), kOk;
  std::printf("%-32s %-6s %-8s %-8s %-8s %s\n", "NAME", "STATE", "THREADS", "KERNEL", "REPLICA", "STRAIN");
  for (const auto& w : r["workers"])
    std::printf("%-32s %-6s %-8d %-8s %-8s %s\n", w["name"].get<std::string>().c_str(),
                w["state"].get<std::string>().c_str(), w["threads"].get<int>(),
                w.value("kernel", std::string()).empty() ? "-" : w["kernel"].get<std::string>().c_str(),
                text(w["replica"]).c_str(),
                w["replica"].is_null() ? "-" : (num(w["strain"], "%.3f") + "/" + num(w["strain_max"], "%.3f")).c_str());
  return kOk;
}

int cmd_results(Connection& c, long long job, bool json_out) {
  const json r = c.request("results", {{"job", job}});
  if (json_out) return print_json(r["replicas"]), kOk;
  // The common columns, then the headline fields of the job's test in the order of its view
  // (crush: strength, strain_at_strength, behaviour, fragments, D, Z), then the error: the
  // same table as `results --db` (report_data.hpp).
  std::fputs(results_table(r).c_str(), stdout);
  return kOk;
}

int cmd_weibull(Connection& c, long long job, bool json_out) {
  const json w = c.request("weibull", {{"job", job}});
  if (json_out) print_json(w);
  else std::cout << weibull_text(w) << "\n";
  return kOk;
}

int cmd_curves(Connection& c, long long job, const std::string& out_dir, bool json_out) {
  const json r = c.request("curves", {{"job", job}});
  std::filesystem::create_directories(out_dir);
  json written = json::array();
  for (const auto& x : r["curves"]) {
    char name[64];
    std::snprintf(name, sizeof name, "replica-%04lld.csv", x["index"].get<long long>());
    const auto path = (std::filesystem::path(out_dir) / name).string();
    try {
      io::write_text_file(path, x["csv"].get<std::string>());
    } catch (const std::runtime_error& e) {
      throw ClientError(kError, e.what());
    }
    written.push_back(path);
  }
  if (json_out) print_json({{"job", job}, {"files", written}});
  else std::printf("%zu curves written to %s\n", written.size(), out_dir.c_str());
  return kOk;
}

int cmd_cancel(Connection& c, long long job, bool json_out) {
  const json r = c.request("cancel", {{"job", job}});
  if (json_out) print_json(r);
  else std::printf("job %lld: %s (%lld running replicas stopped)\n", job, text(r["state"]).c_str(),
                   r["stopped"].get<long long>());
  return kOk;
}

}  // namespace powdem::client
