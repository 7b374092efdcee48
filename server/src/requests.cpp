// Client requests: submit, status, jobs, workers, results, weibull, curves, cancel.
#include <spdlog/spdlog.h>
#include "broker.hpp"
#include "powdem/analysis/weibull_analysis.hpp"
#include "powdem/io/weibull_json.hpp"
#include "powdem/io/json_text.hpp"
#include "powdem/io/spec.hpp"

namespace powdem::server {

using nlohmann::json;
using proto::Command;

namespace {
long long job_arg(const json& body) {
  if (!body.contains("job") || !body["job"].is_number_integer())
    throw RequestError("bad_request", "/job: required integer job id");
  return body["job"].get<long long>();
}
}  // namespace

void Broker::on_client(const std::string& peer, const proto::Envelope& e) {
  try {
    send(peer, Command::Reply, e.job, handle_request(e.body));
  } catch (const RequestError& err) {
    send(peer, Command::Error, e.job, {{"error", err.what()}, {"code", err.code}});
  }
}

json Broker::job_status(long long job) {
  json j = store_.job(job);
  if (j.is_null()) throw RequestError("not_found", "no job " + std::to_string(job));
  // Progress: finished replicas plus the strain reached by the running ones.
  double progress = j["done"].get<double>() + j["failed"].get<double>() + j["cancelled"].get<double>();
  for (const auto& [peer, w] : workers_)
    if (w.job == job && w.replica && w.strain_max > 0) progress += std::min(1.0, w.strain / w.strain_max);
  j["progress"] = progress / std::max(1.0, j["replicas"].get<double>());
  return j;
}

json Broker::worker_list() {
  json out = json::array();
  const double now = clock_();
  for (const auto& [peer, w] : workers_) {
    out.push_back({{"name", w.name}, {"host", w.host}, {"threads", w.threads},
                   {"state", w.replica ? "busy" : "idle"},
                   {"replica", w.replica ? json(*w.replica) : json(nullptr)},
                   {"job", w.job ? json(w.job) : json(nullptr)},
                   {"strain", w.strain}, {"strain_max", w.strain_max},
                   {"expires_in", w.expiry - now}});
  }
  return out;
}

// The issue-9 analysis of a job (docs/STATISTICS.md), the same numbers as
// `powdem weibull JOB --db FILE` (client/src/report_data.cpp): the same exclusions, the same
// analysis and options, io::weibull_json. The simulated reference distributions depend on N
// only and cost tens of milliseconds in this single-threaded loop: kept per N.
json Broker::weibull(long long job) {
  const auto sample = store_.weibull_sample(job);
  if (!sample)
    throw RequestError("bad_request", "job " + std::to_string(job) + ": test '" + store_.job_test(job) +
                                          "' declares no scalar strength (its view has no strength column): "
                                          "no Weibull fit");
  const auto& strengths = sample->strengths;
  try {
    const int n = static_cast<int>(strengths.size());
    if (n < 2) (void)analysis::analyse_weibull(strengths);  // throws, with the --db path's message
    auto ref = weibull_references_.find(n);
    if (ref == weibull_references_.end()) {
      if (weibull_references_.size() > 64) weibull_references_.clear();
      ref = weibull_references_.emplace(n, analysis::weibull_reference(n)).first;
    }
    json out = {{"job", job}};
    out.update(io::weibull_json(analysis::analyse_weibull(strengths, ref->second), sample->excluded));
    return out;
  } catch (const std::invalid_argument& err) {
    throw RequestError("not_ready", "job " + std::to_string(job) + ": no Weibull fit for " +
                                        std::to_string(strengths.size()) + " usable replicas: " + err.what());
  }
}

json Broker::handle_request(const json& body) {
  const std::string op = body.value("op", std::string());
  const double now = clock_();
  if (op == "submit") {
    if (!body.contains("spec")) throw RequestError("bad_request", "/spec: required");
    json spec = body["spec"];
    // As for a spec file (io/json_text.hpp): no U+0000 anywhere (named in full, where the
    // validator's message would be cut at it), and 60.0 or 1e2 is the integer it writes.
    if (const std::string at = io::find_nul_string(spec); !at.empty())
      throw RequestError("bad_spec", at + ": holds U+0000 (NUL), which no field name or value accepts");
    io::integral_numbers_to_integers(spec);
    try {
      spec = io::validate_job_spec(spec);
    } catch (const io::SpecError& err) {
      throw RequestError("bad_spec", err.what());
    }
    const long long job = store_.submit(spec, now);
    spdlog::info("job {} submitted: {} replicas of {}", job, spec["replicas"].get<long long>(), spec.value("name", "?"));
    return {{"job", job}};
  }
  if (op == "status") {
    if (body.contains("job")) return job_status(job_arg(body));
    json jobs = json::array();
    for (const auto& j : store_.jobs(true)) jobs.push_back(job_status(j["job"].get<long long>()));
    return {{"jobs", jobs}, {"workers", workers_.size()}, {"queued", store_.queued_count()}};
  }
  if (op == "jobs") return {{"jobs", store_.jobs(body.value("active", false))}};
  if (op == "workers") return {{"workers", worker_list()}};
  if (op == "results" || op == "weibull" || op == "curves" || op == "cancel") {
    const long long job = job_arg(body);
    if (!store_.job_exists(job)) throw RequestError("not_found", "no job " + std::to_string(job));
    if (op == "results") {
      const std::string test = store_.job_test(job);
      return {{"job", job}, {"test", test}, {"columns", store_.headline_columns(test)}, {"replicas", store_.replicas(job)}};
    }
    if (op == "curves") return {{"job", job}, {"curves", store_.curves(job)}};
    if (op == "cancel") {
      const auto running = store_.cancel(job, now);
      for (auto& [peer, w] : workers_)
        if (w.replica && std::find(running.begin(), running.end(), *w.replica) != running.end())
          send(w.peer, Command::Cancel, std::to_string(job), {{"replica", *w.replica}});
      spdlog::info("job {} cancelled ({} running replicas stopped)", job, running.size());
      return {{"job", job}, {"state", store_.job(job)["state"]}, {"stopped", running.size()}};
    }
    return weibull(job);
  }
  throw RequestError("bad_request", "/op: unknown request '" + op +
                                        "' (submit, status, jobs, workers, results, weibull, curves, cancel)");
}

}  // namespace powdem::server
