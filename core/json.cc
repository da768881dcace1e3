#include "core/json.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/check.h"

namespace tp {

std::string DumpJson(const Json& j, int indent) {
  return j.dump(indent, ' ', /*ensure_ascii=*/false, Json::error_handler_t::replace);
}

void WriteJsonFile(const std::string& path, const Json& j, int indent) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    TP_THROW_UNLESS(f.good(), path << ": cannot write (" << std::strerror(errno) << ")");
    f << DumpJson(j, indent) << '\n';
    f.flush();
    TP_THROW_UNLESS(f.good(), path << ": write failed (" << std::strerror(errno) << ")");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    TP_THROW(path << ": cannot move the report into place (" << std::strerror(err) << ")");
  }
}

Json ReadJsonFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  TP_THROW_UNLESS(f.good(), path << ": cannot read (" << std::strerror(errno) << ")");
  std::stringstream s;
  s << f.rdbuf();
  try {
    return Json::parse(s.str());
  } catch (const nlohmann::json::parse_error& e) {
    TP_THROW(path << ": not valid JSON at byte " << e.byte << " (" << e.what() << ")");
  }
}

Json ToJson(const Summary& s, double scale) {
  Json j;
  j["n"] = s.n;
  j["mean"] = s.mean * scale;
  j["min"] = s.min * scale;
  j["p50"] = s.p50 * scale;
  j["p95"] = s.p95 * scale;
  j["max"] = s.max * scale;
  return j;
}

}  // namespace tp
