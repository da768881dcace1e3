// tp_listen and tp_publish_synthetic as programs: exit codes, and tp_listen's PLY of the received
// scene (background plus the latest regions) read back.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "acquisition/point_region.h"
#include "core/json.h"
#include "core/subprocess.h"
#include "core/test_support.h"

namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

int ExitCode(const std::string& cmd) { return tp::RunShell(cmd + " >/dev/null 2>&1"); }

TEST(TransportTools, ExitCodes) {
  EXPECT_EQ(ExitCode(std::string(TP_LISTEN) + " --help"), 0);
  EXPECT_EQ(ExitCode(std::string(TP_LISTEN) + " --bogus"), 2);
  EXPECT_EQ(ExitCode(std::string(TP_LISTEN) + " --partition 'a*' --duration 0.1"), 3);
  EXPECT_EQ(ExitCode(std::string(TP_PUBLISH_SYNTHETIC) + " --help"), 0);
  EXPECT_EQ(ExitCode(std::string(TP_PUBLISH_SYNTHETIC) + " --rate 0"), 3);
  EXPECT_EQ(ExitCode(std::string(TP_PUBLISH_SYNTHETIC) + " --codec gzip --frames 1"), 3);
  EXPECT_EQ(ExitCode(std::string(TP_PUBLISH_SYNTHETIC) + " --resolution 0 --frames 1"), 3);
}

#ifdef TP_BENCH_TRANSPORT
// tp_bench_transport --regions: a folder that is not one, or holds no region file, is refused
// before anything is measured (exit 3), naming the folder.
TEST(TransportTools, BenchRegionsRejectsABadFolder) {
  const std::string bench = TP_BENCH_TRANSPORT;
  const std::string dir = tp::testing::MakeTempDir("tp_bench_regions");
  const std::string log = dir + "/log.txt";
  EXPECT_EQ(tp::RunShell(bench + " --codec-only --regions " + dir + "/absent > " + log + " 2>&1"),
            3);
  EXPECT_NE(ReadFile(log).find(dir + "/absent: not a folder"), std::string::npos) << ReadFile(log);
  EXPECT_EQ(tp::RunShell(bench + " --codec-only --regions " + dir + " > " + log + " 2>&1"), 3);
  EXPECT_NE(ReadFile(log).find("no region file"), std::string::npos) << ReadFile(log);
}
#endif

TEST(TransportTools, ListenWritesTheReceivedSceneToPly) {
  const std::string dir = tp::testing::MakeTempDir("tp_listen_ply");
  const std::string partition = "tp_tools_" + std::to_string(getpid());
  // Publisher: background of 5000 points and two regions of 1000, every 50 ms, until killed.
  std::vector<std::string> args = {TP_PUBLISH_SYNTHETIC,
                                   "--partition",
                                   partition,
                                   "--rate",
                                   "20",
                                   "--regions",
                                   "2",
                                   "--points",
                                   "1000",
                                   "--background-points",
                                   "5000",
                                   "--quiet"};
  tp::Subprocess publisher(args);
  const std::string ply = dir + "/scene.ply";
  const int rc = ExitCode(std::string(TP_LISTEN) + " --partition " + partition +
                          " --duration 2.5 --quiet --ply " + ply);
  publisher.Kill();  // killed, not stopped: it does not get to remove its regions
  ASSERT_EQ(rc, 0);
  std::vector<Eigen::Vector3f> points;
  std::vector<tp::acq::Rgb8> colors;
  tp::acq::ReadPly(ply, &points, &colors);
  EXPECT_EQ(points.size(), 5000u + 2 * 1000u);
  EXPECT_EQ(colors.size(), points.size());
}

// tp_publish_synthetic stamps every region when it produces the frame; tp_listen splits the age
// at take into capture -> write and write -> take. Known relations: every region carries a stamp
// (none unknown, none in the future: one host, one CLOCK_REALTIME), and as each region's
// capture -> take is the sum of its two non-negative parts, every percentile of it is at least
// that of either part (the same set of regions).
TEST(TransportTools, ListenReportsTheCaptureAgeInParts) {
  const std::string dir = tp::testing::MakeTempDir("tp_listen_age");
  const std::string partition = "tp_tools_age_" + std::to_string(getpid());
  tp::Subprocess publisher({TP_PUBLISH_SYNTHETIC, "--partition", partition, "--rate", "20",
                            "--regions", "2", "--points", "2000", "--quiet"});
  const std::string out = dir + "/listen.json";
  const int rc = tp::RunShell(std::string(TP_LISTEN) + " --partition " + partition +
                              " --duration 2.5 --quiet --json > " + out);
  publisher.Kill();
  ASSERT_EQ(rc, 0);
  const tp::Json j = tp::ReadJsonFile(out);
  EXPECT_EQ(j.at("clock_skew"), 0);
  EXPECT_EQ(j.at("unknown_capture"), 0);
  const tp::Json& t0 = j.at("sources").at("t0");
  ASSERT_GT(t0.at("regions").get<int64_t>(), 0) << j.dump(1);
  ASSERT_EQ(t0.at("with_capture"), t0.at("regions"));  // every region stamped
  for (const char* p : {"p50", "p95", "p99"}) {
    const std::string s = p;
    const double c2w = t0.at("capture_to_write_" + s + "_ms").get<double>();
    const double w2t = t0.at("write_to_take_" + s + "_ms").get<double>();
    const double c2t = t0.at("capture_to_take_" + s + "_ms").get<double>();
    EXPECT_GE(c2w, 0.0) << p;
    EXPECT_GE(w2t, 0.0) << p;
    EXPECT_GE(c2t, c2w) << p;
    EXPECT_GE(c2t, w2t) << p;
  }
}

}  // namespace
