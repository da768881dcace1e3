#include "core/report_json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "core/check.h"
#include "core/test_support.h"

namespace tp {
namespace {

// Known answers by hand: {1, 2, 3, 4, 10} s scaled to ms; type-7 p95 = 4 + 0.8 * 6 = 8.8.
TEST(ReportJsonTest, SummaryIsTheSixKeysScaled) {
  const Json j = SummaryJson({0.010, 0.003, 0.001, 0.004, 0.002}, 1e3);
  ASSERT_EQ(j.size(), 6u);
  EXPECT_EQ(j["n"].get<int>(), 5);
  EXPECT_NEAR(j["mean"].get<double>(), 4.0, 1e-12);
  EXPECT_NEAR(j["min"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(j["p50"].get<double>(), 3.0, 1e-12);
  EXPECT_NEAR(j["p95"].get<double>(), 8.8, 1e-12);
  EXPECT_NEAR(j["max"].get<double>(), 10.0, 1e-12);
  // The key order is the one every report reads.
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"n", "mean", "min", "p50", "p95", "max"}));
}

TEST(ReportJsonTest, EmptySampleHasNullStatistics) {
  const Json j = SummaryJson({}, 1e3);
  EXPECT_EQ(j["n"].get<int>(), 0);
  // NaN in memory (as ToJson), written as null.
  for (const char* k : {"mean", "min", "p50", "p95", "max"})
    EXPECT_TRUE(std::isnan(j[k].get<double>())) << k;
  EXPECT_EQ(DumpJson(j, -1), R"({"n":0,"mean":null,"min":null,"p50":null,"p95":null,"max":null})");
}

TEST(ReportJsonTest, SamplesOrNullAndVectors) {
  EXPECT_EQ(DumpJson(SamplesJson({0.5, 0.25}, 1e3), -1), "[500.0,250.0]");
  EXPECT_EQ(DumpJson(SamplesJson({}, 1e3), -1), "[]");
  EXPECT_EQ(DumpJson(SamplesJson({std::numeric_limits<double>::quiet_NaN()}), -1), "[null]");
  EXPECT_TRUE(OrNull(false, 3.0).is_null());
  EXPECT_EQ(OrNull(true, 3.0).get<double>(), 3.0);
  EXPECT_EQ(DumpJson(Vec3Json(Eigen::Vector3d(1, -2, 0.5)), -1), "[1.0,-2.0,0.5]");
}

TEST(ReportJsonTest, EmitWritesTheFileAndNamesAnUnwritablePath) {
  const std::string dir = ::testing::TempDir() + "/report_json_test";
  std::filesystem::create_directories(dir);
  const Json j = {{"a", 1}, {"b", SummaryJson({2.0})}};
  EmitReport(j, dir + "/r.json", false);
  EXPECT_EQ(ReadJsonFile(dir + "/r.json"), j);
  EmitReport(j, "", false);  // no path: nothing written, no error
  const std::string bad = dir + "/no_such_dir/r.json";
  const std::string msg = InputErrorMessage([&] { EmitReport(j, bad, false); });
  EXPECT_NE(msg.find(bad), std::string::npos) << msg;
}

}  // namespace
}  // namespace tp
