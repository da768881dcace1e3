#include "core/test_support.h"

#include <cstdlib>
#include <filesystem>
#include <random>

#include "core/check.h"

namespace tp {

std::string InputErrorMessage(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "<no tp::InputError thrown>";
}

}  // namespace tp

namespace tp::testing {

std::string DatasetsDir() {
  if (const char* env = std::getenv("TP_DATASETS"); env != nullptr && *env != '\0') return env;
  return TP_DEFAULT_DATASETS_DIR;
}

std::string FindDataset(const std::string& relative) {
  const std::filesystem::path p = std::filesystem::path(DatasetsDir()) / relative;
  return std::filesystem::exists(p) ? p.string() : std::string();
}

bool MissingIsFailure() {
  const char* env = std::getenv("TP_REQUIRE_DATASETS");
  return env != nullptr && std::string(env) == "1";
}

std::string MakeTempDir(const std::string& prefix) {
  std::random_device rd;
  for (int attempt = 0; attempt < 100; ++attempt) {
    const auto p = std::filesystem::temp_directory_path() /
                   (prefix + "_" + std::to_string(rd()) + std::to_string(attempt));
    if (std::filesystem::create_directories(p)) return p.string();
  }
  return {};
}

}  // namespace tp::testing
