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

// True when TP_REQUIRE_DATASETS=1 (CI): a missing data set, binary or tool is then a failure, not a
// skip, so that a run cannot pass by testing nothing.
bool MissingIsFailure();

}  // namespace tp::testing

// NOLINTBEGIN(bugprone-macro-parentheses): `message` is a stream expression and `var` the name
// being declared; neither can be parenthesised.

// Skips the current gtest with `message` (a stream expression) when something it needs is missing,
// or fails it when TP_REQUIRE_DATASETS=1.
#define TP_SKIP_OR_FAIL(message)                                                   \
  do {                                                                             \
    if (::tp::testing::MissingIsFailure()) {                                       \
      GTEST_FAIL() << message << " (TP_REQUIRE_DATASETS=1: missing is a failure)"; \
    }                                                                              \
    GTEST_SKIP() << message;                                                       \
  } while (false)

// Skips (or fails, see TP_SKIP_OR_FAIL) the current gtest with a message naming the variable when
// `relative` is not present.
#define TP_REQUIRE_DATASET(var, relative)                                                \
  const std::string var = ::tp::testing::FindDataset(relative);                          \
  if (var.empty()) {                                                                     \
    TP_SKIP_OR_FAIL("third-party data '" << (relative) << "' not found under "           \
                                         << ::tp::testing::DatasetsDir()                 \
                                         << "; set TP_DATASETS to the datasets folder"); \
  }
// NOLINTEND(bugprone-macro-parentheses)
