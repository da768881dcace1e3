// One JSON writer for every report of the project: nlohmann-json (Debian's nlohmann-json3-dev)
// with insertion-ordered keys, so a report reads in the order it was written.
//
//   tp::Json j;
//   j["rate_hz"] = 999.7;               // doubles: shortest text that reads back to the same value
//   j["latency_ms"] = tp::ToJson(tp::Summarize(samples));
//   tp::WriteJsonFile("out/report.json", j);
//
// Escaping is the library's (RFC 8259). Non-finite numbers have no JSON form: they are written as
// null, which is what a reader such as Python's json module then sees as None. Strings must be
// UTF-8; invalid bytes are replaced (U+FFFD) rather than thrown on, so a report is never lost to a
// stray byte in a file name.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "core/stats.h"

namespace tp {

using Json = nlohmann::ordered_json;

// The text of `j`: `indent` < 0 gives one line, otherwise pretty-printed with that many spaces.
std::string DumpJson(const Json& j, int indent = 2);

// Writes `j` (and a final newline) to `path`, through a temporary file renamed into place, so a
// reader never sees half a report. Throws tp::InputError naming the path when it cannot be written.
void WriteJsonFile(const std::string& path, const Json& j, int indent = 2);

// Reads and parses `path`. Throws tp::InputError naming the path, and the byte where parsing
// failed.
Json ReadJsonFile(const std::string& path);

// {"n", "mean", "min", "p50", "p95", "max"}, each value multiplied by `scale` (e.g. 1e3 for s ->
// ms).
Json ToJson(const Summary& s, double scale = 1.0);

}  // namespace tp
