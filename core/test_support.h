// Shared helpers for tests: where third-party data lives, and skipping when it is absent.
#pragma once

#include <functional>
#include <string>

namespace tp {

// Runs f and returns the message of the tp::InputError it throws, or "<no tp::InputError thrown>".
std::string InputErrorMessage(const std::function<void()>& f);

}  // namespace tp

namespace tp::testing {

// The folder with third-party test data: $TP_DATASETS if set, else ../shared/datasets relative to
// the repository root.
std::string DatasetsDir();

// Path of `relative` inside DatasetsDir(), or "" if it does not exist.
std::string FindDataset(const std::string& relative);

// A fresh, empty temporary folder for one test (removed by the caller or left in /tmp).
std::string MakeTempDir(const std::string& prefix);

}  // namespace tp::testing

// Skips the current gtest with a message naming the variable when `relative` is not present.
#define TP_REQUIRE_DATASET(var, relative)                                                       \
  const std::string var = ::tp::testing::FindDataset(relative);                                 \
  if (var.empty()) {                                                                            \
    GTEST_SKIP() << "third-party data '" << (relative) << "' not found under "                  \
                 << ::tp::testing::DatasetsDir() << "; set TP_DATASETS to the datasets folder"; \
  }
