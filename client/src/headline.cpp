#include "headline.hpp"
#include <cstdio>
#include "report_data.hpp"

namespace powdem::client {

using json = nlohmann::json;

HeadlineMeans headline_means(const json& reply) {
  HeadlineMeans h;
  h.means = json::object();
  h.columns = json::array();
  const json& rows = reply.contains("replicas") ? reply["replicas"] : json::array();
  for (const auto& r : rows) h.done += r.value("state", std::string()) == "done";
  for (const auto& c : reply.value("columns", json::array())) {
    const std::string col = c.get<std::string>();
    double sum = 0;
    long long k = 0;
    for (const auto& r : rows)
      if (r.value("state", std::string()) == "done" && r.value(col, json()).is_number()) sum += r[col].get<double>(), ++k;
    if (k > 0) h.means[col] = sum / double(k), h.columns.push_back(col);
  }
  return h;
}

std::string headline_text(const json& means, const json& columns) {
  std::string text;
  for (const auto& c : columns) {
    const std::string col = c.get<std::string>();
    const json& v = means.value(col, json());
    if (!v.is_number()) continue;
    const bool pa = pascal_column(col);
    char b[96];
    std::snprintf(b, sizeof b, "%s%s %.4g%s", text.empty() ? "" : ", ", col.c_str(), (pa ? 1e-6 : 1.0) * v.get<double>(),
                  pa ? " MPa" : "");
    text += b;
  }
  return text.empty() ? "-" : text;
}

}  // namespace powdem::client
