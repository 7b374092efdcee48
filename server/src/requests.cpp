// Client requests: submit, status, jobs, workers, results, weibull, curves, cancel.
#include <spdlog/spdlog.h>
#include "broker.hpp"
#include "powdem/analysis/weibull.hpp"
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

json Broker::handle_request(const json& body) {
  const std::string op = body.value("op", std::string());
  const double now = clock_();
  if (op == "submit") {
    if (!body.contains("spec")) throw RequestError("bad_request", "/spec: required");
    json spec;
    try {
      spec = io::validate_job_spec(body["spec"]);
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
          send(peer, Command::Cancel, std::to_string(job), {{"replica", *w.replica}});
      spdlog::info("job {} cancelled ({} running replicas stopped)", job, running.size());
      return {{"job", job}, {"state", store_.job(job)["state"]}, {"stopped", running.size()}};
    }
    const auto found = store_.strengths(job);
    if (!found)
      throw RequestError("bad_request", "job " + std::to_string(job) + ": test '" + store_.job_test(job) +
                                            "' declares no scalar strength (its view has no strength column): "
                                            "no Weibull fit");
    const auto& strengths = *found;
    try {
      const auto ls = analysis::fit_weibull(strengths);
      const auto mle = analysis::fit_weibull_mle(strengths);
      return {{"job", job}, {"n", ls.n}, {"sigma0", ls.sigma0}, {"m", ls.m}, {"r2", ls.r2},
              {"not_quasi_static", store_.not_quasi_static(job)},
              {"method", "least squares, P_f = (i-0.3)/(N+0.4)"},
              {"mle", {{"sigma0", mle.sigma0}, {"m", mle.m}, {"r2", mle.r2}}}};
    } catch (const std::invalid_argument& err) {
      throw RequestError("not_ready", "job " + std::to_string(job) + ": no Weibull fit for " +
                                          std::to_string(strengths.size()) + " finished replicas: " + err.what());
    }
  }
  throw RequestError("bad_request", "/op: unknown request '" + op +
                                        "' (submit, status, jobs, workers, results, weibull, curves, cancel)");
}

}  // namespace powdem::server
