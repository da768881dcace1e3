#include "core/report_json.h"

#include <cstdio>

#include "core/stats.h"

namespace tp {

Json SummaryJson(const std::vector<double>& samples, double scale) {
  return ToJson(Summarize(samples), scale);
}

Json SamplesJson(const std::vector<double>& samples, double scale) {
  Json a = Json::array();
  for (double x : samples) a.push_back(x * scale);
  return a;
}

Json OrNull(bool present, double value) { return present ? Json(value) : Json(nullptr); }

Json Vec3Json(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

void EmitReport(const Json& report, const std::string& path, bool to_stdout) {
  if (!path.empty()) WriteJsonFile(path, report);
  if (to_stdout) std::printf("%s\n", DumpJson(report).c_str());
}

}  // namespace tp
