// The fuzzers' findings as tests (issue 17 part 1), in the normal build and `make test`.
//
// Replay: every seed (fuzz/corpus/<name>/) and every committed crash input (fuzz/regressions/
// <name>/) goes through the same fuzz target the libFuzzer harness runs (fuzz/fuzz_targets.h): a
// target returns 0 for input it rejects with the parser's clear error, so an escaping exception or
// a crash fails here. Under `make test-asan` the replay also runs with AddressSanitizer and UBSan.
// Then one test per bug, named for it, checks the clear error its minimised input now gets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "acquisition/point_region.h"
#include "calib/rig.h"
#include "core/check.h"
#include "core/yaml.h"
#include "datasets/dataset_io.h"
#include "datasets/synthetic/scene.h"
#include "fuzz/fuzz_targets.h"
#include "fuzz/region_sample.h"
#include "local_station/site.h"
#include "transport/region_codec.h"
#include "transport/region_subscriber.h"

namespace tp::fuzz {
namespace {

namespace fs = std::filesystem;

const fs::path kFuzzDir = TP_FUZZ_DIR;

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<fs::path> FilesIn(const fs::path& dir) {
  std::vector<fs::path> files;
  if (!fs::is_directory(dir)) return files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// Replays every file of fuzz/<kind>/<target>/ and returns how many there were.
int Replay(const NamedTarget& t, const std::string& kind) {
  int n = 0;
  for (const fs::path& f : FilesIn(kFuzzDir / kind / t.name)) {
    const std::string bytes = ReadBytes(f);
    SCOPED_TRACE(f.string());
    int rc = -1;
    EXPECT_NO_THROW(rc = t.target(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
    EXPECT_EQ(rc, 0);
    ++n;
  }
  return n;
}

TEST(FuzzReplay, EveryHarnessHasASeedCorpusAndReplaysItCleanly) {
  for (const NamedTarget& t : AllTargets()) {
    SCOPED_TRACE(t.name);
    EXPECT_GE(Replay(t, "corpus"), 1) << "fuzz/corpus/" << t.name << "/ is empty or missing";
  }
}

TEST(FuzzReplay, EveryCommittedCrashInputIsRejectedCleanly) {
  int total = 0;
  for (const NamedTarget& t : AllTargets()) total += Replay(t, "regressions");
  RecordProperty("regression_inputs", total);
}

// The message of the InputError `parse` throws ("" when it throws none).
template <typename F>
std::string InputErrorOf(F&& parse) {
  try {
    parse();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string RegressionFile(const std::string& target, const std::string& file) {
  const fs::path p = kFuzzDir / "regressions" / target / file;
  EXPECT_TRUE(fs::exists(p)) << p;
  return ReadBytes(p);
}

// Bug 1 (fuzz_station_sample): FillRegionTimes took take - write in int64; a remote writer's
// source timestamp far in the past overflowed it (UBSan: signed integer overflow,
// transport/region_subscriber.cc:50). Now the latency is finite and taken in double.
TEST(FuzzRegression, StationSampleLatencyOverflowSourceTimestamp) {
  const std::string bytes =
      RegressionFile("station_sample", "latency_overflow_source_timestamp.bin");
  ASSERT_GE(bytes.size(), kRegionSampleHeaderSize);
  int64_t capture = 0, write = 0, take = 0;
  std::memcpy(&capture, bytes.data() + 40, 8);
  std::memcpy(&write, bytes.data() + 48, 8);
  std::memcpy(&take, bytes.data() + 56, 8);
  int64_t ignored = 0;
  ASSERT_TRUE(__builtin_sub_overflow(take, write, &ignored)) << "the input no longer overflows";
  transport::RegionInfo info;
  transport::FillRegionTimes(capture, write, take, &info);
  EXPECT_DOUBLE_EQ(info.latency_s, (static_cast<double>(take) - static_cast<double>(write)) * 1e-9);
  // And the other side: write + tolerance overflowed for a write stamp near INT64_MAX. A capture
  // at INT64_MAX is within the tolerance of such a write, so it is believed, 10 ns before it.
  const int64_t kMax = std::numeric_limits<int64_t>::max();
  transport::FillRegionTimes(kMax - 10, kMax, kMax, &info);
  EXPECT_FALSE(info.clock_skew);
  EXPECT_DOUBLE_EQ(info.capture_to_write_s, 10e-9);
  EXPECT_DOUBLE_EQ(info.latency_s, 0.0);
  const uint8_t* d = reinterpret_cast<const uint8_t*>(bytes.data());
  EXPECT_EQ(FuzzStationSample(d, bytes.size()), 0);
}

// Bug 2 (fuzz_rig_yaml, fuzz_camera_info, fuzz_dataset_yaml, fuzz_scene): an empty key in a nested
// map ("  : x") makes OpenCV 4.6's YAML parser throw std::length_error (basic_string::_M_create),
// which YamlReader did not turn into InputError: every YAML file of the project crashed the
// process. Now it is "<file>: not valid YAML (...)".
TEST(FuzzRegression, YamlNestedEmptyKeyOpenCvLengthError) {
  const std::string kWant = "not valid YAML";
  std::string msg = InputErrorOf(
      [] { ParseRig(RegressionFile("rig_yaml", "opencv_nested_empty_key_min.yaml"), "rig.yaml"); });
  EXPECT_NE(msg.find("rig.yaml: " + kWant), std::string::npos) << msg;
  msg = InputErrorOf([] {
    ParseCameraInfo(RegressionFile("camera_info", "opencv_nested_empty_key_min.yaml"), "ci.yaml");
  });
  EXPECT_NE(msg.find("ci.yaml: " + kWant), std::string::npos) << msg;
  msg = InputErrorOf([] {
    ParseDatasetInfo(RegressionFile("dataset_yaml", "opencv_nested_empty_key_min.yaml"), "d.yaml");
  });
  EXPECT_NE(msg.find("d.yaml: " + kWant), std::string::npos) << msg;
  msg = InputErrorOf(
      [] { ParseScene(RegressionFile("scene", "opencv_nested_empty_key_min.yaml"), "s.yaml"); });
  EXPECT_NE(msg.find("s.yaml: " + kWant), std::string::npos) << msg;
  // The inputs the fuzzers found, as found.
  for (const char* t : {"rig_yaml", "camera_info", "dataset_yaml", "scene"}) {
    msg = InputErrorOf([&] {
      YamlReader::FromString(RegressionFile(t, "opencv_nested_empty_key_found.yaml"), t);
    });
    EXPECT_NE(msg.find(kWant), std::string::npos) << t << ": " << msg;
  }
}

// Bug 3 (fuzz_ply): a colour value outside 0..255 (ASCII PLY "256", or a float colour) was cast to
// uint8_t: undefined behaviour (UBSan: 256 is outside the range of representable values,
// acquisition/point_region.cc:229). Now an InputError naming the vertex and the property.
TEST(FuzzRegression, PlyColour256OutsideUchar) {
  std::vector<Eigen::Vector3f> points;
  std::vector<acq::Rgb8> colors;
  const std::string msg = InputErrorOf([&] {
    acq::ParsePly(RegressionFile("ply", "colour_256_outside_uchar_min.ply"), "c.ply", &points,
                  &colors);
  });
  EXPECT_NE(msg.find("c.ply: vertex 0: colour 'red' is 256, outside 0..255"), std::string::npos)
      << msg;
  const std::string found = InputErrorOf([&] {
    acq::ParsePly(RegressionFile("ply", "colour_256_outside_uchar_found.ply"), "f.ply", &points,
                  &colors);
  });
  EXPECT_NE(found.find("f.ply: vertex 0: colour 'red' is 256"), std::string::npos) << found;
}

// Bug 4 (found reading the PLY reader while its fuzzer ran, then run through fuzz_ply: ASan
// allocation-size-too-big): the header's vertex count went straight to reserve(), so a 120-byte
// file with "element vertex 100000000000" asked for 1.2 TB (std::bad_alloc without ASan). Now the
// reserve is capped and the file fails at its first missing vertex.
TEST(FuzzRegression, PlyVertexCount1e11Reserve) {
  std::vector<Eigen::Vector3f> points;
  std::vector<acq::Rgb8> colors;
  const std::string msg = InputErrorOf([&] {
    acq::ParsePly(RegressionFile("ply", "vertex_count_1e11_reserve.ply"), "big.ply", &points,
                  &colors);
  });
  EXPECT_NE(msg.find("big.ply: truncated at vertex 0 of 100000000000"), std::string::npos) << msg;
}

// Bug 5 (fuzz_rig_yaml): YamlNode::AsInt cast a real value to int before checking that it fits
// (UBSan: 6.66667e+87 is outside the range of representable values of type 'int',
// core/yaml.cc:103): every integer field of every YAML file. Now an InputError naming the field.
TEST(FuzzRegression, YamlIntFieldOutOfIntRange) {
  std::string msg = InputErrorOf([] {
    ParseRig(RegressionFile("rig_yaml", "image_width_1e10_int_overflow_min.yaml"), "r.yaml");
  });
  EXPECT_NE(msg.find("r.yaml: cameras[0].image_width: expected an integer, got 1e+10"),
            std::string::npos)
      << msg;
  msg = InputErrorOf([] {
    ParseRig(RegressionFile("rig_yaml", "image_width_6.7e87_int_overflow_found.yaml"), "f.yaml");
  });
  EXPECT_NE(msg.find("image_width: expected an integer, got 6.66667e+87"), std::string::npos)
      << msg;
  // The edges of int still read.
  const YamlReader r = YamlReader::FromString("a: 2147483647.0\nb: -2147483648.0\n", "e.yaml");
  EXPECT_EQ(YamlNode::Root(r).GetInt("a"), std::numeric_limits<int>::max());
  EXPECT_EQ(YamlNode::Root(r).GetInt("b"), std::numeric_limits<int>::min());
}

// Bug 6 (fuzz_site): a referenced file's name longer than the OS allows (a 300-byte component:
// ENAMETOOLONG) made std::filesystem::exists throw filesystem_error out of ParseSite
// (local_station/site.cc FileField). Now the field is named: "... does not exist (File name too
// long)".
TEST(FuzzRegression, SiteFileNameTooLong) {
  std::string msg = InputErrorOf([] {
    station::ParseSite(RegressionFile("site", "file_name_too_long_min.yaml"), "s.yaml",
                       TP_SITE_DIR);
  });
  EXPECT_NE(msg.find("s.yaml: contact: "), std::string::npos) << msg;
  EXPECT_NE(msg.find("does not exist (File name too long)"), std::string::npos) << msg;
  msg = InputErrorOf([] {
    station::ParseSite(RegressionFile("site", "file_name_too_long_found.yaml"), "f.yaml",
                       TP_SITE_DIR);
  });
  EXPECT_NE(msg.find("(File name too long)"), std::string::npos) << msg;
}

}  // namespace
}  // namespace tp::fuzz
