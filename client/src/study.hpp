#pragma once
// Parameter studies (docs/REPORTS.md): schemas/study.schema.json, the points (the Cartesian
// product of the sweep), their run on a local pool (submitted to its coordinator, which
// records the study in the database's studies table), and their status. Earlier versions
// of `study run` kept their records in DB.studies.json beside the database; those are
// still read.
#include <string>
#include <vector>
#include <nlohmann/json.hpp>

namespace powdem::client {

// Reads and validates a study file; throws ClientError(kBadSpec) naming the field, and for a
// point whose spec is not a valid job spec, the point and the field.
nlohmann::json load_study(const std::string& file);

struct StudyPoint {
  nlohmann::json values;  // swept path -> value
  nlohmann::json spec;    // the job spec of this point
};
std::vector<StudyPoint> study_points(const nlohmann::json& study);

std::string study_record_path(const std::string& db_file);
// The record of one study by id (a number), name or study file (its name; the latest run):
// the studies table first, then an older DB.studies.json.
nlohmann::json find_study_record(const std::string& db_file, const std::string& id_or_file);

// {"study", "name", "points": [...], "size_scaling": [...]} (docs/REPORTS.md).
nlohmann::json study_status(const std::string& db_file, const nlohmann::json& record);

int cmd_study_run(const std::string& file, const std::string& db_file, int workers, int threads, bool json_out);
int cmd_study_status(const std::string& id_or_file, const std::string& db_file, bool json_out);

class Connection;
// The same JSON as study_status, from a running coordinator (its `study` request).
nlohmann::json study_status_remote(Connection& c, long long id);
// `powdem study submit STUDY.json`: validated as `study run` validates it, then one job per
// point on the coordinator, in one transaction (docs/SERVICE.md, Studies).
int cmd_study_submit(Connection& c, const std::string& file, bool json_out);
// `powdem study status ID` against a running coordinator (ID: a number or a name).
int cmd_study_status(Connection& c, const std::string& id, bool json_out);
// `powdem study list`: the coordinator's studies (c), or those of a database file (its
// tables and the FILE.studies.json records of `study run`).
int cmd_study_list(Connection* c, const std::string& db_file, bool json_out);

}  // namespace powdem::client
