#include "study.hpp"
#include "headline.hpp"

#include <algorithm>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>
#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>
#include "client.hpp"
#include "pool.hpp"
#include "db_read.hpp"
#include "powdem/analysis/weibull_scaling.hpp"
#include "powdem/io/spec.hpp"
#include "report_data.hpp"
#include "study_schema.hpp"  // generated from schemas/study.schema.json

namespace powdem::client {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// valijson context ["<root>", "[sweep]", "[diameter]"] -> "/sweep/diameter".
std::string pointer(const std::vector<std::string>& context) {
  std::string out;
  for (std::string part : context) {
    if (part == "<root>") continue;
    if (part.size() >= 2 && part.front() == '[' && part.back() == ']') part = part.substr(1, part.size() - 2);
    if (part.size() >= 2 && part.front() == '"' && part.back() == '"') part = part.substr(1, part.size() - 2);
    out += "/" + part;
  }
  return out.empty() ? "(root)" : out;
}

std::string check_study_schema(const json& value) {
  static const json document = json::parse(generated::kStudySchema);
  static const valijson::Schema& schema = *[] {
    static valijson::Schema s;
    valijson::SchemaParser parser(valijson::SchemaParser::kDraft7);
    valijson::adapters::NlohmannJsonAdapter adapter(document);
    parser.populateSchema(adapter, s);
    return &s;
  }();
  valijson::Validator validator(valijson::Validator::kStrongTypes);
  valijson::ValidationResults results;
  valijson::adapters::NlohmannJsonAdapter adapter(value);
  if (validator.validate(schema, adapter, &results)) return {};
  valijson::ValidationResults::Error error, deepest;
  while (results.popError(error))
    if (error.context.size() >= deepest.context.size()) deepest = error;
  return pointer(deepest.context) + ": " + deepest.description;
}

void set_path(json& spec, const std::string& path, const json& value) {
  json* node = &spec;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = path.find('.', start);
    const std::string key = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (dot == std::string::npos) {
      (*node)[key] = value;
      return;
    }
    json& next = (*node)[key];
    if (!next.is_object()) next = json::object();
    node = &next;
    start = dot + 1;
  }
}

std::string values_text(const json& values) {
  std::string s;
  for (const auto& [k, v] : values.items()) s += (s.empty() ? "" : ", ") + k + " = " + (v.is_string() ? v.get<std::string>() : v.dump());
  return s;
}

json read_records(const std::string& db_file) {
  const std::string path = study_record_path(db_file);
  if (!fs::exists(path)) return json{{"studies", json::array()}};
  try {
    return io::read_json_file(path);
  } catch (const io::SpecError& e) {
    throw ClientError(kError, e.what());
  }
}

// A study of the database's own tables (`powdem study submit`), as a record: {study, name,
// points: [{job, values}]}; null if the file has no such study (or no studies table).
json table_record(const std::string& db_file, const std::string& id_or_name) {
  if (!fs::exists(db_file)) return nullptr;
  DbReader db(db_file);
  return db.study(id_or_name);
}
}  // namespace

json load_study(const std::string& file) {
  json study;
  try {
    study = io::read_json_file(file);
  } catch (const io::SpecError& e) {
    throw ClientError(kBadSpec, e.what());
  }
  if (const std::string err = check_study_schema(study); !err.empty()) throw ClientError(kBadSpec, file + ": " + err);
  try {
    (void)study_points(study);
  } catch (const ClientError& e) {
    throw ClientError(e.code, file + ": " + e.what());
  }
  return study;
}

std::vector<StudyPoint> study_points(const json& study) {
  std::vector<std::pair<std::string, json>> sweep;
  for (const auto& [k, v] : study["sweep"].items()) sweep.emplace_back(k, v);
  std::vector<StudyPoint> points;
  std::vector<std::size_t> at(sweep.size(), 0);
  while (true) {
    StudyPoint p{json::object(), study["base"]};
    for (std::size_t a = 0; a < sweep.size(); ++a) {
      p.values[sweep[a].first] = sweep[a].second[at[a]];
      set_path(p.spec, sweep[a].first, sweep[a].second[at[a]]);
    }
    const std::string label = "point " + std::to_string(points.size() + 1) + " (" + values_text(p.values) + ")";
    if (!p.spec.contains("name")) p.spec["name"] = study["name"].get<std::string>() + ": " + values_text(p.values);
    try {
      io::check_job_spec(p.spec);
    } catch (const io::SpecError& e) {
      throw ClientError(kBadSpec, label + ": " + e.what());
    }
    points.push_back(std::move(p));
    std::size_t a = sweep.size();
    while (a-- > 0) {
      if (++at[a] < sweep[a].second.size()) break;
      at[a] = 0;
    }
    if (a == static_cast<std::size_t>(-1)) break;
  }
  return points;
}

std::string study_record_path(const std::string& db_file) { return db_file + ".studies.json"; }

json find_study_record(const std::string& db_file, const std::string& id_or_file) {
  std::string name = id_or_file;
  if (fs::is_regular_file(id_or_file)) name = load_study(id_or_file)["name"];
  // The database's studies table first: `study submit` and (since the records file was
  // retired) `study run` record their studies there, in one id space.
  const json table = table_record(db_file, name);
  // Then FILE.studies.json, written by `study run` of earlier versions (its ids were its
  // own and may repeat those of the table: the table wins, the record says so).
  const json records = read_records(db_file);
  const json* found = nullptr;
  for (const auto& r : records["studies"])
    if (std::to_string(r["study"].get<long long>()) == name || r["name"] == name) found = &r;  // the latest
  if (!table.is_null()) {
    if (found && (*found)["name"] != table["name"])
      std::fprintf(stderr, "powdem: study '%s' is study %lld '%s' of the studies table; %s also holds an older record "
                   "'%s' under that id: ask for it by name\n", id_or_file.c_str(), table["study"].get<long long>(),
                   table["name"].get<std::string>().c_str(), study_record_path(db_file).c_str(),
                   (*found)["name"].get<std::string>().c_str());
    return table;
  }
  if (found) return *found;
  throw ClientError(kNotFound, "no study '" + id_or_file + "' in the studies table of " + db_file + " or in " +
                                   study_record_path(db_file));
}

namespace {
// One point of a study as both sources give it: a database file (load_job, report_data.cpp)
// or a running coordinator (its `study` request, server/src/requests.cpp).
struct PointData {
  json job, values;
  json state, bond_state;
  double diameter = 0;
  long long n = 0;      // used replicas (docs/STATISTICS.md exclusions)
  json excluded;        // by reason
  json weibull;         // io::weibull_json of the job, or null (fewer than 2 used)
  double rumpf = std::nan("");  // mean Rumpf estimate of the used replicas, NaN if none
  json means;           // a test without a scalar strength (compact): headline_means, or null
};

// The headline means of a point whose test has no strength column (its `results` reply).
json point_means(const json& results_reply) {
  for (const auto& c : results_reply.value("columns", json::array()))
    if (c == "strength") return nullptr;
  const HeadlineMeans h = headline_means(results_reply);
  return json{{"done", h.done}, {"test", results_reply.value("test", json())}, {"values", h.means}, {"columns", h.columns}};
}

// {"study", "name", "points", "size_scaling"} from the points' data: the table of
// docs/REPORTS.md, the fit of sigma_0 = C (2R)^-n per group (docs/STATISTICS.md).
json status_json(const json& id, const json& name, const std::vector<PointData>& data) {
  json points = json::array();
  std::vector<std::pair<json, analysis::SizeScalingPoint>> fit_points;  // (group, point)
  std::vector<json> groups;  // bond state and the swept values but the diameter
  for (const auto& d : data) {
    json out = {{"job", d.job}};
    for (const auto& [k, v] : d.values.items()) out[k] = v;
    out["state"] = d.state;
    out["n"] = d.n;
    const json& w = d.weibull;
    out["sigma0"] = w.is_object() ? w["mle"]["sigma0"] : json(nullptr);
    out["sigma0_ci"] = w.is_object() ? w["mle"]["sigma0_ci"] : json(nullptr);
    out["m"] = w.is_object() ? w["mle"]["m"] : json(nullptr);
    out["m_ci"] = w.is_object() ? w["mle"]["m_ci"] : json(nullptr);
    out["excluded"] = d.excluded;
    if (!d.means.is_null()) out["means"] = d.means;
    points.push_back(out);
    if (!d.means.is_null()) continue;  // no strength, no size scaling of it
    json group = {{"bond_state", d.bond_state}};
    for (const auto& [k, v] : d.values.items())
      if (k != "diameter") group[k] = v;
    if (std::find(groups.begin(), groups.end(), group) == groups.end()) groups.push_back(group);
    // Intervals exist (at least the analysis' minimum of replicas): the fit weights by them.
    if (w.is_object() && w.value("enough", false) && w["mle"]["sigma0_ci"].is_array()) {
      const json& mle = w["mle"];
      fit_points.emplace_back(group, analysis::SizeScalingPoint{
                                         d.diameter, mle["sigma0"].get<double>(),
                                         {mle["sigma0_ci"][0].get<double>(), mle["sigma0_ci"][1].get<double>()},
                                         mle.value("confidence", 0.95), d.rumpf});
    }
  }
  json scaling = json::array();
  for (const auto& g : groups) {
    std::vector<analysis::SizeScalingPoint> pts;
    for (const auto& [gg, p] : fit_points)
      if (gg == g) pts.push_back(p);
    json s = g;
    s["jobs"] = pts.size();
    try {
      const auto f = analysis::fit_size_scaling(pts);
      s["exponent"] = f.law.exponent;
      s["exponent_ci"] = {f.exponent_ci[0], f.exponent_ci[1]};
      s["prefactor"] = f.law.prefactor;
      s["chi2"] = f.chi2;
      s["dof"] = f.dof;
      if (f.has_rumpf) s["rumpf_exponent"] = f.rumpf.exponent;
      s["warnings"] = f.warnings;
    } catch (const std::invalid_argument& e) {
      s["exponent"] = nullptr;
      s["exponent_ci"] = nullptr;
      s["prefactor"] = nullptr;
      s["error"] = std::to_string(pts.size()) + " point(s) with intervals (at least 5 replicas each): " + e.what();
    }
    scaling.push_back(s);
  }
  return {{"study", id}, {"name", name}, {"points", points}, {"size_scaling", scaling}};
}

}  // namespace

json study_status(const std::string& db_file, const json& record) {
  DbReader db(db_file);
  std::vector<PointData> data;
  for (const auto& p : record["points"]) {
    const JobData d = load_job(db, p["job"].get<long long>());
    data.push_back({p["job"], p["values"], d.info["state"], d.info["bond_state"], d.info["diameter"].get<double>(),
                    static_cast<long long>(d.strengths.size()), d.excluded, d.weibull, d.mean_rumpf,
                    point_means(db.results(p["job"].get<long long>()))});
  }
  return status_json(record["study"], record["name"], data);
}

json study_status_remote(Connection& c, long long id) {
  const json r = c.request("study", {{"study", id}});
  std::vector<PointData> data;
  for (const auto& p : r["points"]) {
    const json& st = p["status"];
    data.push_back({p["job"], p["values"], st["state"], st["bond_state"], st["diameter"].get<double>(),
                    p["n"].get<long long>(), p["excluded"], p["weibull"],
                    p["rumpf"].is_number() ? p["rumpf"].get<double>() : std::nan(""),
                    point_means(c.request("results", {{"job", p["job"]}}))});
    if (data.back().weibull.is_object()) data.back().weibull.erase("job");
  }
  return status_json(r["study"], r["name"], data);
}

int cmd_study_run(const std::string& file, const std::string& db_file, int workers, int threads, bool json_out) {
  const json study = load_study(file);
  const auto points = study_points(study);
  const std::string name = study["name"];
  // One private pool for the whole study, which is submitted as `powdem study submit`
  // submits it: its points are jobs of the database's studies table (one id space with the
  // coordinator's studies), queued together so the workers go from one point's replicas to
  // the next without waiting for a point's last replica.
  LocalPool pool(db_file, workers, threads, "powdem-study.log", "powdem study");
  Connection& c = pool.connection();
  json submitted_points = json::array();
  for (const auto& p : points) submitted_points.push_back({{"values", p.values}, {"spec", p.spec}});
  json r;
  try {
    r = pool.first_request("study_submit", {{"study", study}, {"points", submitted_points}}, "study");
  } catch (const ClientError& e) {
    if (e.code == kBadSpec) throw ClientError(e.code, file + ": " + e.what());
    throw;
  }
  const long long id = r["study"].get<long long>();
  std::vector<long long> jobs;
  for (const auto& j : r["jobs"]) jobs.push_back(j.get<long long>());
  const fs::path dir = fs::path("powdem-study-" + std::to_string(id));
  fs::create_directories(dir);
  std::fprintf(stderr, "powdem study: study %lld '%s', %zu points (jobs %lld-%lld), database %s\n", id, name.c_str(),
               points.size(), jobs.front(), jobs.back(), db_file.c_str());
  std::vector<bool> ended(jobs.size(), false);
  std::size_t n_ended = 0;
  int worst = kOk;
  while (n_ended < jobs.size()) {
    if (pool.interrupted()) {
      for (std::size_t k = 0; k < jobs.size(); ++k)
        if (!ended[k]) c.request("cancel", {{"job", jobs[k]}});
      std::fprintf(stderr, "powdem study: interrupted, study %lld cancelled (%zu of %zu points had ended)\n", id,
                   n_ended, jobs.size());
      return kCancelled;
    }
    pool.check_children();
    for (std::size_t k = 0; k < jobs.size(); ++k) {
      if (ended[k]) continue;
      const json st = c.request("status", {{"job", jobs[k]}});
      if (!job_ended(st)) continue;
      ended[k] = true;
      ++n_ended;
      const fs::path point_dir = dir / ("point-" + std::to_string(k + 1));
      fs::create_directories(point_dir);
      std::ofstream(point_dir / "spec.json") << points[k].spec.dump(2) << "\n";
      const std::string text = write_job_outputs(c, jobs[k], st, point_dir.string());
      std::fprintf(stderr, "powdem study: point %zu/%zu (%s) ended: %zu of %zu points\n", k + 1, points.size(),
                   values_text(points[k].values).c_str(), n_ended, jobs.size());
      if (!json_out) std::fputs(text.c_str(), stdout);
      const int rc = exit_for_state(st);
      if (rc != kOk && worst == kOk) worst = rc;
    }
    if (n_ended < jobs.size()) std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  const json status = study_status_remote(c, id);
  pool.stop();
  if (json_out) std::cout << status.dump(2) << "\n";
  else std::printf("study %lld: %zu points done; powdem study status %lld --db %s; powdem report --study %lld --db %s --out DIR\n",
                   id, points.size(), id, db_file.c_str(), id, db_file.c_str());
  return worst;
}

namespace {
int print_study_status(const json& s, bool json_out) {
  if (json_out) return std::cout << s.dump(2) << "\n", kOk;
  std::printf("study %lld '%s'\n", s["study"].get<long long>(), s["name"].get<std::string>().c_str());
  auto fmt3 = [](const json& v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3g", v.get<double>());
    return std::string(b);
  };
  auto mpa = [](const json& v) {
    if (!v.is_number()) return std::string("-");
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", v.get<double>() * 1e-6);
    return std::string(b);
  };
  for (const auto& p : s["points"]) {
    std::string values;
    for (const auto& [k, v] : p.items())
      if (k != "job" && k != "state" && k != "n" && k != "sigma0" && k != "sigma0_ci" && k != "m" && k != "m_ci" &&
          k != "excluded" && k != "means")
        values += (values.empty() ? "" : ", ") + k + " = " + (v.is_string() ? v.get<std::string>() : v.dump());
    if (p.contains("means")) {  // no scalar strength: the means of the headline columns
      const json& m = p["means"];
      const long long slow = p["excluded"].is_object() ? p["excluded"].value("not_quasi_static", 0LL) : 0LL;
      std::printf("  job %-4lld %-9s %s, %lld done%s: %s  (%s)\n", p["job"].get<long long>(),
                  p["state"].get<std::string>().c_str(), m["test"].is_string() ? m["test"].get<std::string>().c_str() : "-",
                  m["done"].get<long long>(), slow > 0 ? (" (" + std::to_string(slow) + " not quasi-static)").c_str() : "",
                  headline_text(m["values"], m["columns"]).c_str(), values.c_str());
      continue;
    }
    std::printf("  job %-4lld %-9s n = %-4lld sigma0 = %s MPa [%s, %s], m = %s  (%s)\n", p["job"].get<long long>(),
                p["state"].get<std::string>().c_str(), p["n"].get<long long>(), mpa(p["sigma0"]).c_str(),
                p["sigma0_ci"].is_array() ? mpa(p["sigma0_ci"][0]).c_str() : "-",
                p["sigma0_ci"].is_array() ? mpa(p["sigma0_ci"][1]).c_str() : "-",
                p["m"].is_number() ? fmt3(p["m"]).c_str() : "-", values.c_str());
  }
  for (const auto& g : s["size_scaling"])
    std::printf("  size scaling %s: exponent %s\n", g["bond_state"].get<std::string>().c_str(),
                g["exponent"].is_number() ? (fmt3(g["exponent"]) + " [" + fmt3(g["exponent_ci"][0]) + ", " + fmt3(g["exponent_ci"][1]) + "]").c_str()
                                          : g.value("error", std::string("-")).c_str());
  return kOk;
}

int print_study_list(const json& list, bool json_out) {
  if (json_out) return std::cout << json{{"studies", list}}.dump(2) << "\n", kOk;
  std::printf("%-6s %-8s %-10s %s\n", "STUDY", "POINTS", "ENDED", "NAME");
  for (const auto& s : list)
    std::printf("%-6lld %-8lld %-10s %s\n", s["study"].get<long long>(), s["points"].get<long long>(),
                s["jobs_ended"].is_number() ? std::to_string(s["jobs_ended"].get<long long>()).c_str() : "-",
                s["name"].get<std::string>().c_str());
  return kOk;
}
}  // namespace

int cmd_study_status(const std::string& id_or_file, const std::string& db_file, bool json_out) {
  return print_study_status(study_status(db_file, find_study_record(db_file, id_or_file)), json_out);
}

int cmd_study_submit(Connection& c, const std::string& file, bool json_out) {
  const json study = load_study(file);  // errors name the file and the field
  json points = json::array();
  for (const auto& p : study_points(study)) points.push_back({{"values", p.values}, {"spec", p.spec}});
  json r;
  try {
    r = c.request("study_submit", {{"study", study}, {"points", points}});
  } catch (const ClientError& e) {
    if (e.code == kBadSpec) throw ClientError(e.code, file + ": " + e.what());
    throw;
  }
  if (json_out) std::cout << r.dump(2) << "\n";
  else std::printf("study %lld: %zu jobs submitted; powdem study status %lld\n", r["study"].get<long long>(),
                   r["jobs"].size(), r["study"].get<long long>());
  return kOk;
}

int cmd_study_status(Connection& c, const std::string& id, bool json_out) {
  if (id.empty() || id.size() > 18 || !std::all_of(id.begin(), id.end(), [](char ch) { return ch >= '0' && ch <= '9'; })) {
    // A name: the latest study of that name on the coordinator.
    long long found = -1;
    const json list = c.request("studies");
    for (const auto& s : list["studies"])
      if (s["name"] == id) found = s["study"].get<long long>();
    if (found < 0) throw ClientError(kNotFound, "no study '" + id + "' on " + c.server());
    return print_study_status(study_status_remote(c, found), json_out);
  }
  return print_study_status(study_status_remote(c, std::stoll(id)), json_out);
}

int cmd_study_list(Connection* c, const std::string& db_file, bool json_out) {
  if (c) return print_study_list(c->request("studies")["studies"], json_out);
  DbReader db(db_file);
  json list = db.studies();
  // The records of `powdem study run` beside the file (source "record"; the tables' are "table").
  for (auto& s : list) s["source"] = "table";
  for (const auto& r : read_records(db_file)["studies"])
    list.push_back({{"study", r["study"]}, {"name", r["name"]}, {"points", r["points"].size()},
                    {"jobs_ended", nullptr}, {"source", "record"}});
  return print_study_list(list, json_out);
}

}  // namespace powdem::client
