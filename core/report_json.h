// The pieces every report of the project writes its JSON with (tp_acquire's stats, the station's
// report, the tp_eval_* tools), on top of core/json.h's writer:
//
//   Json j;
//   j["build_ms"] = tp::SummaryJson(build_s, 1e3);     // {n, mean, min, p50, p95, max}; null
//   j["build_ms_samples"] = tp::SamplesJson(build_s, 1e3);  //   statistics when there are none
//   j["fault_t"] = tp::OrNull(fault_t >= 0, fault_t);
//   tp::EmitReport(j, stats_json_path, print_json);   // file (atomic) and/or stdout
//
// A distribution is always the same six keys, so a reader (scripts/make_report.py) finds p95
// wherever a report has a distribution; an empty sample gives n = 0 and null for the rest.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/json.h"

namespace tp {

// ToJson(Summarize(v), scale): {"n", "mean", "min", "p50", "p95", "max"}, values times `scale`;
// n = 0 and null statistics for an empty sample.
Json SummaryJson(const std::vector<double>& samples, double scale = 1.0);

// The samples as a JSON array, each times `scale` (non-finite ones as null, json.h).
Json SamplesJson(const std::vector<double>& samples, double scale = 1.0);

// `value` when `present`, else null.
Json OrNull(bool present, double value);

// [x, y, z].
Json Vec3Json(const Eigen::Vector3d& v);

// Writes a report: to `path` (WriteJsonFile: atomic, throws InputError naming the path) when
// `path` is not empty, and pretty-printed on stdout when `to_stdout`.
void EmitReport(const Json& report, const std::string& path, bool to_stdout);

}  // namespace tp
