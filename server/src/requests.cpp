// Client requests: submit, status, jobs, workers, results, weibull, curves, cancel, and the
// studies: study_submit, study, studies.
#include <cstdio>
#include <spdlog/spdlog.h>
#include "broker.hpp"
#include "powdem/proto/limits.hpp"
#include "powdem/analysis/weibull_analysis.hpp"
#include "powdem/io/weibull_json.hpp"
#include "powdem/io/cost_estimate.hpp"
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

// A job spec as `submit` takes it; errors are prefixed with `where` (e.g. "/points/2/spec").
// Then the replica's estimated cost against the coordinator's budget (io/cost_estimate.hpp):
// a spec that would run for ever or exhaust a worker is refused here, naming the field.
json checked_spec(json spec, const std::string& where, const io::Budget& budget) {
  if (const std::string e = proto::oversized_field(spec); !e.empty()) throw RequestError("bad_spec", where + e);
  const bool adaptive = spec.is_object() && spec.contains("adaptive");
  // As for a spec file (io/json_text.hpp): no U+0000 anywhere (named in full, where the
  // validator's message would be cut at it), and 60.0 or 1e2 is the integer it writes.
  if (const std::string at = io::find_nul_string(spec); !at.empty())
    throw RequestError("bad_spec", where + at + ": holds U+0000 (NUL), which no field name or value accepts");
  io::integral_numbers_to_integers(spec);
  try {
    json normal = io::validate_job_spec(spec);
    // The schema's default filling creates every absent object, `adaptive` too (with only
    // its min_replicas, which the schema itself then refuses: rel_halfwidth is required). A
    // job without `adaptive` is stored without it.
    if (!adaptive) normal.erase("adaptive");
    if (const std::string why = io::budget_refusal(io::estimate_cost(normal), budget); !why.empty())
      throw RequestError("bad_spec", where + why);
    return normal;
  } catch (const io::SpecError& err) {
    throw RequestError("bad_spec", where.empty() ? std::string(err.what()) : where + ": " + err.what());
  }
}

// Points of one study a coordinator takes at most (each is a job with its replicas).
constexpr std::size_t kMaxStudyPoints = 10000;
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
  // Adaptive replica count (docs/SERVICE.md): whether and why the job stopped early.
  const json stop = store_.adaptive_stop(job);
  j["stopped_early"] = !stop.is_null();
  if (j["spec"].contains("adaptive")) {
    json a = j["spec"]["adaptive"];
    a["stopped_early"] = !stop.is_null();
    if (!stop.is_null()) a.update(stop);
    j["adaptive"] = a;
    if (!stop.is_null()) j["stop_reason"] = stop["reason"];
  }
  return j;
}

json Broker::worker_list() {
  json out = json::array();
  const double now = clock_();
  for (const auto& [peer, w] : workers_) {
    out.push_back({{"name", w.name}, {"host", w.host}, {"threads", w.threads}, {"kernel", w.kernel},
                   {"state", w.replica ? "busy" : "idle"},
                   {"replica", w.replica ? json(*w.replica) : json(nullptr)},
                   {"job", w.job ? json(w.job) : json(nullptr)},
                   {"strain", w.strain}, {"strain_max", w.strain_max}, {"steps", w.steps},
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

void Broker::check_adaptive(long long job) {
  const json j = store_.job(job);
  if (!j.is_object() || !j["spec"].contains("adaptive") || !j["spec"]["adaptive"].is_object()) return;
  if (j["state"] != "queued" && j["state"] != "running") return;
  if (j["queued"].get<long long>() == 0 || !store_.adaptive_stop(job).is_null()) return;  // nothing left to stop
  const json& a = j["spec"]["adaptive"];
  const double rel = a.at("rel_halfwidth").get<double>();
  const long long min_replicas = a.value("min_replicas", 10LL);  // the schema's default
  const auto sample = store_.weibull_sample(job);
  if (!sample || static_cast<long long>(sample->strengths.size()) < min_replicas) return;
  // The same analysis as `powdem weibull` (docs/STATISTICS.md): used = done, quasi-static,
  // with a strength; the 95 % interval of the MLE sigma_0.
  json w;
  try {
    w = weibull(job);
  } catch (const RequestError&) {
    return;
  }
  const json& mle = w["mle"];
  if (!mle["sigma0"].is_number() || !mle["sigma0_ci"].is_array() || !mle["sigma0_ci"][0].is_number() ||
      !mle["sigma0_ci"][1].is_number())
    return;
  const double s0 = mle["sigma0"].get<double>(), lo = mle["sigma0_ci"][0].get<double>(),
               hi = mle["sigma0_ci"][1].get<double>();
  // Narrower than +- rel x sigma_0 on both sides (the interval need not be symmetric).
  if (!(s0 - lo <= rel * s0 && hi - s0 <= rel * s0)) return;
  char text[256];
  std::snprintf(text, sizeof text,
                "95 %% interval of sigma_0 [%.4g, %.4g] MPa within +- %.3g x sigma_0 (%.4g MPa) after %zu used replicas",
                lo * 1e-6, hi * 1e-6, rel, s0 * 1e-6, sample->strengths.size());
  const long long cancelled = store_.stop_adaptive(job, text, sample->used_replicas, s0, lo, hi, clock_());
  spdlog::info("job {} stopped early: {}; {} queued replicas cancelled, running ones finish", job, text, cancelled);
}

json Broker::handle_request(const json& body) {
  const std::string op = body.value("op", std::string());
  const double now = clock_();
  if (op == "submit") {
    if (!body.contains("spec")) throw RequestError("bad_request", "/spec: required");
    const json spec = checked_spec(body["spec"], "", options_.budget);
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
  if (op == "study_submit") {
    // The client expands the study into its points (client/src/study.cpp, the Cartesian
    // product of the sweep) and sends them with the study; each point's spec is checked here
    // as `submit` checks one, and the study is stored only if all are valid (one
    // transaction: no half-submitted study, docs/SERVICE.md, Studies).
    if (!body.contains("study") || !body["study"].is_object()) throw RequestError("bad_request", "/study: required object");
    const json& study = body["study"];
    if (!study.contains("name") || !study["name"].is_string() || study["name"].get<std::string>().empty())
      throw RequestError("bad_spec", "/study/name: required non-empty string");
    if (!body.contains("points") || !body["points"].is_array() || body["points"].empty())
      throw RequestError("bad_request", "/points: required non-empty array");
    if (body["points"].size() > kMaxStudyPoints)
      throw RequestError("bad_spec", "/points: " + std::to_string(body["points"].size()) + " points, at most " +
                                         std::to_string(kMaxStudyPoints));
    json points = json::array();
    long long total = 0;
    for (std::size_t k = 0; k < body["points"].size(); ++k) {
      const json& p = body["points"][k];
      const std::string where = "/points/" + std::to_string(k);
      if (!p.is_object() || !p.contains("values") || !p["values"].is_object() || !p.contains("spec"))
        throw RequestError("bad_request", where + ": required object with values (object) and spec");
      json spec = checked_spec(p["spec"], where + "/spec", options_.budget);
      total += spec["replicas"].get<long long>();
      points.push_back({{"values", p["values"]}, {"spec", std::move(spec)}});
    }
    const std::string name = study["name"];
    const long long id = store_.submit_study(name, study, points, now);
    const json record = store_.study(id);
    spdlog::info("study {} submitted: {} points, {} replicas, '{}'", id, points.size(), total, name);
    json jobs = json::array();
    for (const auto& p : record["points"]) jobs.push_back(p["job"]);
    return {{"study", id}, {"jobs", jobs}};
  }
  if (op == "study") {
    if (!body.contains("study") || !body["study"].is_number_integer())
      throw RequestError("bad_request", "/study: required integer study id");
    const long long id = body["study"].get<long long>();
    json record = store_.study(id);
    if (record.is_null()) throw RequestError("not_found", "no study " + std::to_string(id));
    // What `powdem study status` computes its table from (client/src/study.cpp): each
    // point's job status, its Weibull analysis as `weibull` gives it (null with the reason
    // below 2 usable replicas) and the mean Rumpf estimate of its used replicas.
    for (auto& p : record["points"]) {
      const long long job = p["job"].get<long long>();
      p["status"] = job_status(job);
      p["status"].erase("spec");
      const auto sample = store_.weibull_sample(job);
      p["n"] = sample ? sample->strengths.size() : 0;
      p["excluded"] = sample ? json(sample->excluded) : json(nullptr);
      p["rumpf"] = store_.mean_rumpf(job);
      try {
        p["weibull"] = weibull(job);
      } catch (const RequestError& e) {
        p["weibull"] = nullptr;
        p["no_fit"] = e.what();
      }
    }
    return record;
  }
  if (op == "studies") return {{"studies", store_.studies()}};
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
                                        "' (submit, status, jobs, workers, results, weibull, curves, cancel, study_submit, study, "
                                        "studies)");
}

}  // namespace powdem::server
