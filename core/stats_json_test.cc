#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "core/check.h"
#include "core/json.h"
#include "core/stats.h"
#include "core/test_support.h"

namespace tp {
namespace {

using ::testing::HasSubstr;

// Known answers by hand: sorted {1, 2, 3, 4, 10}, type-7 percentile h = q (n - 1).
TEST(StatsTest, PercentileInterpolatesBetweenOrderStatistics) {
  const std::vector<double> v = {10, 3, 1, 4, 2};
  EXPECT_DOUBLE_EQ(Percentile(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(Percentile(v, 0.5), 3.0);    // h = 2
  EXPECT_DOUBLE_EQ(Percentile(v, 0.95), 8.8);   // h = 3.8: 4 + 0.8 * 6
  EXPECT_DOUBLE_EQ(Percentile(v, 0.25), 2.0);   // h = 1
  EXPECT_DOUBLE_EQ(Percentile(v, 0.375), 2.5);  // h = 1.5
  EXPECT_DOUBLE_EQ(Percentile(v, 1.0), 10.0);
  EXPECT_DOUBLE_EQ(Percentile({7.0}, 0.95), 7.0);
  EXPECT_TRUE(std::isnan(Percentile({}, 0.5)));
  EXPECT_THAT(InputErrorMessage([] { Percentile({1.0}, 1.5); }), HasSubstr("q = 1.5"));
  EXPECT_THAT(InputErrorMessage([] { Percentile({1.0}, -0.1); }), HasSubstr("outside [0, 1]"));
}

TEST(StatsTest, MeanRmsStdAndSummary) {
  const std::vector<double> v = {2, 4, 4, 4, 5, 5, 7, 9};  // mean 5, population std 2
  EXPECT_DOUBLE_EQ(Mean(v), 5.0);
  EXPECT_DOUBLE_EQ(StdDev(v), 2.0);
  EXPECT_DOUBLE_EQ(Rms({3.0, 4.0}), std::sqrt(12.5));
  const Summary s = Summarize(v);
  EXPECT_EQ(s.n, 8u);
  EXPECT_DOUBLE_EQ(s.mean, 5.0);
  EXPECT_DOUBLE_EQ(s.min, 2.0);
  EXPECT_DOUBLE_EQ(s.max, 9.0);
  EXPECT_DOUBLE_EQ(s.p50, 4.5);               // h = 3.5 between 4 and 5
  EXPECT_DOUBLE_EQ(s.p95, 7.0 + 0.65 * 2.0);  // h = 6.65 between 7 and 9
  const Summary e = Summarize({});
  EXPECT_EQ(e.n, 0u);
  EXPECT_TRUE(std::isnan(e.mean) && std::isnan(e.p95));
  EXPECT_TRUE(std::isnan(Mean({})) && std::isnan(Rms({})) && std::isnan(StdDev({})));
}

TEST(JsonTest, EscapesStringsKeepsOrderAndWritesNonFiniteAsNull) {
  Json j;
  j["z_first"] = 1;
  j["name"] = "a \"quoted\"\\ name\n\t\x01";
  j["nan"] = std::nan("");
  j["inf"] = INFINITY;
  j["x"] = 0.1;
  j["big"] = 123456789012345.0;
  const std::string s = DumpJson(j, -1);
  EXPECT_EQ(s,
            "{\"z_first\":1,\"name\":\"a \\\"quoted\\\"\\\\ name\\n\\t\\u0001\",\"nan\":null,"
            "\"inf\":null,\"x\":0.1,\"big\":123456789012345.0}");
  // Round trip through the parser gives the same values.
  const Json back = Json::parse(s);
  EXPECT_EQ(back["name"], j["name"]);
  EXPECT_TRUE(back["nan"].is_null());
  EXPECT_DOUBLE_EQ(back["x"].get<double>(), 0.1);
}

TEST(JsonTest, InvalidUtf8IsReplacedNotThrown) {
  Json j;
  j["file"] = std::string("bad\xff.png");
  EXPECT_EQ(DumpJson(j, -1), "{\"file\":\"bad\xef\xbf\xbd.png\"}");
}

TEST(JsonTest, SummaryWithScale) {
  const Json j = ToJson(Summarize({0.001, 0.002, 0.003}), 1e3);
  EXPECT_EQ(j["n"], 3);
  EXPECT_DOUBLE_EQ(j["p50"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j["max"].get<double>(), 3.0);
  EXPECT_EQ(std::vector<std::string>({"n", "mean", "min", "p50", "p95", "max"}), [&] {
    std::vector<std::string> k;
    for (const auto& it : j.items()) k.push_back(it.key());
    return k;
  }());
}

TEST(JsonTest, FilesRoundTripAndErrorsNameThePath) {
  const std::string dir = testing::MakeTempDir("tp_json");
  Json j;
  j["rate_hz"] = 999.5;
  j["list"] = {1, 2, 3};
  WriteJsonFile(dir + "/r.json", j);
  EXPECT_EQ(ReadJsonFile(dir + "/r.json"), j);
  EXPECT_THAT(InputErrorMessage([&] { WriteJsonFile(dir + "/no/such/dir/r.json", j); }),
              HasSubstr(dir + "/no/such/dir/r.json: cannot write"));
  EXPECT_THAT(InputErrorMessage([&] { ReadJsonFile(dir + "/missing.json"); }),
              HasSubstr(dir + "/missing.json: cannot read"));
  std::ofstream(dir + "/bad.json") << "{\"a\": 1,";
  EXPECT_THAT(InputErrorMessage([&] { ReadJsonFile(dir + "/bad.json"); }),
              HasSubstr(dir + "/bad.json: not valid JSON at byte"));
}

}  // namespace
}  // namespace tp
