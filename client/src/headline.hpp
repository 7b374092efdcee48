#pragma once
// The headline of a job whose test has no scalar strength (compact): the mean of each numeric
// headline column over its finished replicas. Used by `powdem run` (its closing line) and
// `powdem study status` (the point's line), from the coordinator's or the database's
// `results` reply {columns, replicas}.
#include <string>
#include <nlohmann/json.hpp>

namespace powdem::client {

struct HeadlineMeans {
  long long done = 0;     // finished replicas
  nlohmann::json means;   // {column: mean} (Pa for stresses)
  nlohmann::json columns; // the columns of `means` in the reply's (the test view's) order
};

HeadlineMeans headline_means(const nlohmann::json& results_reply);

// "col 1.23 MPa, col2 0.456" in the order of `columns` (stresses in MPa, %.4g), or "-".
std::string headline_text(const nlohmann::json& means, const nlohmann::json& columns);

}  // namespace powdem::client
