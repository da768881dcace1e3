#include "datasets/dataset_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>

#include "core/check.h"
#include "core/test_support.h"
#include "core/yaml.h"

namespace tp {
namespace {

namespace fs = std::filesystem;

// rig.yaml stores world_from_cam as a rotation matrix, so the quaternion comes back through a
// matrix -> quaternion conversion that rounds in the last bits; everything else must be exact.
constexpr double kRigRotationTolerance = 1e-14;

// Runs `f`, expects an InputError, and checks that its message contains every one of `parts`.
std::string ExpectInputError(const std::function<void()>& f,
                             std::initializer_list<std::string> parts) {
  try {
    f();
  } catch (const InputError& e) {
    std::string msg = e.what();
    for (const std::string& p : parts)
      EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
    return msg;
  }
  ADD_FAILURE() << "expected tp::InputError";
  return {};
}

bool BitEqual(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != b.type() || a.size() != b.size()) return false;
  for (int r = 0; r < a.rows; ++r)
    if (std::memcmp(a.ptr(r), b.ptr(r), a.cols * a.elemSize()) != 0) return false;
  return true;
}

std::string ReadBytes(const std::string& path) { return ReadTextFile(path); }
void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

// A fresh temporary folder, removed when the test ends.
class TempDir {
 public:
  explicit TempDir(const char* name)
      : path_(testing::MakeTempDir(std::string("tp_datasets_") + name)) {
    EXPECT_FALSE(path_.empty());
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string operator+(const char* rel) const { return path_ + rel; }

 private:
  std::string path_;
};

// ---------------------------------------------------------------------------------------------
// PFM

TEST(Pfm, RoundTripIsBitExactIncludingSpecialValues) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(-1000.f, 1000.f);
  cv::Mat m(5, 7, CV_32FC1);  // not square, so width/height and row order are both exercised
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) m.at<float>(r, c) = u(rng);
  m.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();
  m.at<float>(0, 1) = std::numeric_limits<float>::infinity();
  m.at<float>(0, 2) = -std::numeric_limits<float>::infinity();
  m.at<float>(1, 0) = -0.0f;
  m.at<float>(1, 1) = std::numeric_limits<float>::denorm_min();
  m.at<float>(1, 2) = -std::numeric_limits<float>::max();
  m.at<float>(4, 6) = -1.5f;
  const TempDir tmp("pfm");
  const std::string path = tmp + "/a.pfm";
  WritePfm(path, m);
  const cv::Mat back = ReadPfm(path);
  EXPECT_TRUE(BitEqual(m, back));
}

TEST(Pfm, WritesLittleEndianBottomRowFirst) {
  cv::Mat m = (cv::Mat_<float>(2, 3) << 1, 2, 3, 4, 5, 6);
  const TempDir tmp("pfm");
  const std::string path = tmp + "/b.pfm";
  WritePfm(path, m);
  const std::string bytes = ReadBytes(path);
  const std::string header = "Pf\n3 2\n-1\n";
  ASSERT_EQ(bytes.substr(0, header.size()), header);
  ASSERT_EQ(bytes.size(), header.size() + 6 * 4);
  const unsigned char* p = reinterpret_cast<const unsigned char*>(bytes.data()) + header.size();
  // First stored float is the bottom-left pixel, 4.0f = 0x40800000, little endian.
  EXPECT_EQ(p[0], 0x00);
  EXPECT_EQ(p[1], 0x00);
  EXPECT_EQ(p[2], 0x80);
  EXPECT_EQ(p[3], 0x40);
}

std::string BigEndianFloat(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  std::string s(4, '\0');
  for (int i = 0; i < 4; ++i) s[i] = static_cast<char>((u >> (24 - 8 * i)) & 0xff);
  return s;
}

TEST(Pfm, ReadsHandMadeBigEndianFile) {
  // 3x2, positive scale = big endian, rows bottom to top: stored row 0 is image row 1.
  std::string bytes = "Pf\n3 2\n1.0\n";
  for (float f : {4.f, -5.f, 6.5f, 1.f, 2.f, std::numeric_limits<float>::infinity()})
    bytes += BigEndianFloat(f);
  const TempDir tmp("pfm");
  const std::string path = tmp + "/be.pfm";
  WriteBytes(path, bytes);
  const cv::Mat m = ReadPfm(path);
  ASSERT_EQ(m.type(), CV_32FC1);
  ASSERT_EQ(m.cols, 3);
  ASSERT_EQ(m.rows, 2);
  EXPECT_EQ(m.at<float>(0, 0), 1.f);
  EXPECT_EQ(m.at<float>(0, 1), 2.f);
  EXPECT_EQ(m.at<float>(0, 2), std::numeric_limits<float>::infinity());
  EXPECT_EQ(m.at<float>(1, 0), 4.f);
  EXPECT_EQ(m.at<float>(1, 1), -5.f);
  EXPECT_EQ(m.at<float>(1, 2), 6.5f);
}

TEST(Pfm, TruncatedFileIsAnErrorNamingTheFile) {
  const TempDir tmp("pfm");
  const std::string path = tmp + "/t.pfm";
  WritePfm(path, cv::Mat(4, 4, CV_32FC1, cv::Scalar(1)));
  const std::string bytes = ReadBytes(path);
  WriteBytes(path, bytes.substr(0, bytes.size() - 5));
  ExpectInputError([&] { ReadPfm(path); }, {path, "truncated"});
  WriteBytes(path, bytes + "xx");
  ExpectInputError([&] { ReadPfm(path); }, {path, "2 unexpected bytes"});
  WriteBytes(path, "Pf\n4 4");
  ExpectInputError([&] { ReadPfm(path); }, {path, "header"});
}

TEST(Pfm, RejectsColourAndMalformedHeaders) {
  const TempDir tmp("pfm");
  const std::string& dir = tmp.path();
  WriteBytes(dir + "/c.pfm", "PF\n1 1\n-1\n" + std::string(12, '\0'));
  ExpectInputError([&] { ReadPfm(dir + "/c.pfm"); }, {dir + "/c.pfm", "3-channel", "'PF'"});
  WriteBytes(dir + "/p5.pfm", "P5\n1 1\n255\n\x01");
  ExpectInputError([&] { ReadPfm(dir + "/p5.pfm"); }, {dir + "/p5.pfm", "not a PFM"});
  WriteBytes(dir + "/neg.pfm", "Pf\n-1 1\n-1\n" + std::string(4, '\0'));
  ExpectInputError([&] { ReadPfm(dir + "/neg.pfm"); }, {dir + "/neg.pfm", "size"});
  WriteBytes(dir + "/scale.pfm", "Pf\n1 1\nabc\n" + std::string(4, '\0'));
  ExpectInputError([&] { ReadPfm(dir + "/scale.pfm"); }, {dir + "/scale.pfm", "scale"});
  ExpectInputError([&] { ReadPfm(dir + "/missing.pfm"); }, {dir + "/missing.pfm"});
  ExpectInputError([&] { WritePfm(dir + "/w.pfm", cv::Mat(2, 2, CV_8UC1)); },
                   {dir + "/w.pfm", "CV_32FC1"});
}

// ---------------------------------------------------------------------------------------------
// Pose streams

Rigid3d RandomPose(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  return Rigid3d(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)),
                 Eigen::Vector3d(n(rng), n(rng), n(rng)));
}

void ExpectPoseStreamsIdentical(const PoseStream& a, const PoseStream& b) {
  EXPECT_EQ(a.name, b.name);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  for (size_t i = 0; i < a.poses.size(); ++i) {
    EXPECT_EQ(a.poses[i].frame_index, b.poses[i].frame_index);
    EXPECT_EQ(a.poses[i].timestamp_s, b.poses[i].timestamp_s);
    EXPECT_EQ(a.poses[i].pose.translation, b.poses[i].pose.translation);
    EXPECT_EQ(a.poses[i].pose.rotation.coeffs(), b.poses[i].pose.rotation.coeffs());
  }
}

TEST(PoseStreamFile, RoundTripIsBitExact) {
  std::mt19937 rng(7);
  PoseStream s{"hmd_from_fiducials", {}};
  for (int i = 0; i < 20; ++i) s.poses.push_back({i * 2, i / 30.0 + 1e-9 * i, RandomPose(rng)});
  const TempDir tmp("poses");
  const std::string path = tmp + "/hmd_from_fiducials.txt";
  WritePoseStream(path, s);
  const std::string text = ReadTextFile(path);
  EXPECT_EQ(text.rfind("# hmd_from_fiducials: frame_index timestamp_s tx ty tz qx qy qz qw\n", 0),
            0u)
      << text;
  ExpectPoseStreamsIdentical(s, ReadPoseStream(path));
}

TEST(PoseStreamFile, MalformedLinesNameFileAndLine) {
  const TempDir tmp("poses");
  const std::string& dir = tmp.path();
  const std::string path = dir + "/a_from_b.txt";
  const std::string header = "# a_from_b: frame_index timestamp_s tx ty tz qx qy qz qw\n";
  const std::string good = "0 0 1 2 3 0 0 0 1\n";
  WriteBytes(path, header + good + "1 0.1 1 2 3 0 0 1\n");
  ExpectInputError([&] { ReadPoseStream(path); }, {path + ":3:", "expected 9 values"});
  WriteBytes(path, header + good + "\n1 0.1 1 2 x 0 0 0 1\n");
  ExpectInputError([&] { ReadPoseStream(path); }, {path + ":4:", "tz"});
  WriteBytes(path, header + "1.5 0.1 1 2 3 0 0 0 1\n");
  ExpectInputError([&] { ReadPoseStream(path); }, {path + ":2:", "frame_index"});
  WriteBytes(path, header + good + "1 0.1 1 2 3 0 0 0 1.001\n");
  ExpectInputError([&] { ReadPoseStream(path); }, {path + ":3:", "not unit"});
  // Within tolerance: accepted.
  WriteBytes(path, header + "1 0.1 1 2 3 0 0 0 1.0000001\n");
  EXPECT_EQ(ReadPoseStream(path).poses.size(), 1u);
}

TEST(PoseStreamFile, NameFallsBackToFileStem) {
  const TempDir tmp("poses");
  const std::string path = tmp + "/world_from_robot.txt";
  WriteBytes(path, "0 0 1 2 3 0 0 0 1\n");
  const PoseStream s = ReadPoseStream(path);
  EXPECT_EQ(s.name, "world_from_robot");
  ASSERT_EQ(s.poses.size(), 1u);
  EXPECT_EQ(s.poses[0].pose.translation, Eigen::Vector3d(1, 2, 3));
}

// ---------------------------------------------------------------------------------------------
// dataset.yaml

DatasetInfo TestInfo() {
  DatasetInfo info;
  info.name = "unit: test \"set\"";
  info.fps = 29.97;
  info.num_frames = 0;
  info.cameras = {"cam0", "cam1", "cam2"};
  info.objects = {{1, "docking_station"}, {7, "robot arm"}};
  info.description = "rendered by a test\nseed 42, \\ backslash: and # hash";
  return info;
}

void ExpectInfoEqual(const DatasetInfo& a, const DatasetInfo& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.fps, b.fps);
  EXPECT_EQ(a.num_frames, b.num_frames);
  EXPECT_EQ(a.cameras, b.cameras);
  EXPECT_EQ(a.has_depth, b.has_depth);
  EXPECT_EQ(a.has_masks, b.has_masks);
  ASSERT_EQ(a.objects.size(), b.objects.size());
  for (size_t i = 0; i < a.objects.size(); ++i) {
    EXPECT_EQ(a.objects[i].id, b.objects[i].id);
    EXPECT_EQ(a.objects[i].name, b.objects[i].name);
  }
  EXPECT_EQ(a.pose_streams, b.pose_streams);
  EXPECT_EQ(a.description, b.description);
}

TEST(DatasetInfoFile, RoundTrip) {
  DatasetInfo info = TestInfo();
  info.num_frames = 12;
  info.has_depth = true;
  info.pose_streams = {"world_from_hmd", "world_from_robot"};
  const TempDir tmp("info");
  const std::string path = tmp + "/dataset.yaml";
  WriteDatasetInfo(info, path);
  ExpectInfoEqual(info, ReadDatasetInfo(path));
  info.objects.clear();
  info.pose_streams.clear();
  info.description.clear();
  WriteDatasetInfo(info, path);
  ExpectInfoEqual(info, ReadDatasetInfo(path));
}

TEST(DatasetInfoFile, ValidationErrorsNameFileAndField) {
  const TempDir tmp("info");
  const std::string path = tmp + "/dataset.yaml";
  const std::string base =
      "format: tp-dataset\nversion: 1\nname: x\nfps: 30\nnum_frames: 2\ncameras: [a, b]\n";
  WriteBytes(path, base);
  EXPECT_EQ(ReadDatasetInfo(path).cameras.size(), 2u);  // optional fields may be left out
  WriteBytes(path, "format: tp-dataset\nversion: 1\nname: x\nnum_frames: 2\ncameras: [a]\n");
  ExpectInputError([&] { ReadDatasetInfo(path); }, {path, "fps"});
  WriteBytes(path, "format: other\nversion: 1\nname: x\nfps: 30\nnum_frames: 2\ncameras: [a]\n");
  ExpectInputError([&] { ReadDatasetInfo(path); }, {path, "format"});
  WriteBytes(path,
             "format: tp-dataset\nversion: 2\nname: x\nfps: 30\nnum_frames: 2\ncameras: [a]\n");
  ExpectInputError([&] { ReadDatasetInfo(path); }, {path, "version"});
  WriteBytes(path,
             "format: tp-dataset\nversion: 1\nname: x\nfps: -1\nnum_frames: 2\ncameras: [a]\n");
  ExpectInputError([&] { ReadDatasetInfo(path); }, {path, "fps"});
  WriteBytes(path,
             "format: tp-dataset\nversion: 1\nname: x\nfps: 30\nnum_frames: -3\ncameras: [a]\n");
  ExpectInputError([&] { ReadDatasetInfo(path); }, {path, "num_frames"});
  WriteBytes(path,
             "format: tp-dataset\nversion: 1\nname: x\nfps: 30\nnum_frames: 2\ncameras: []\n");
  ExpectInputError([&] { ReadDatasetInfo(path); }, {path, "cameras"});
  WriteBytes(path,
             "format: tp-dataset\nversion: 1\nname: x\nfps: 30\nnum_frames: 2\ncameras: [a, a]\n");
  ExpectInputError([&] { ReadDatasetInfo(path); }, {path, "cameras[1]", "'a'"});
  WriteBytes(path, base + "objects:\n  - id: 300\n    name: big\n");
  ExpectInputError([&] { ReadDatasetInfo(path); }, {path, "objects[0].id", "300"});
  WriteBytes(path, base + "objects:\n  - id: 3\n    name: p\n  - id: 3\n    name: q\n");
  ExpectInputError([&] { ReadDatasetInfo(path); }, {path, "objects[1].id", "twice"});
  WriteBytes(path, base + "objects:\n  - id: 3\n");
  ExpectInputError([&] { ReadDatasetInfo(path); }, {path, "objects[0].name"});
  DatasetInfo long_text = TestInfo();
  long_text.description = std::string(5000, 'x');  // OpenCV's YAML parser could not read it back
  ExpectInputError([&] { WriteDatasetInfo(long_text, path); }, {path, "description", "too long"});
  WriteBytes(path, base + "has_depth: maybe\n");
  ExpectInputError([&] { ReadDatasetInfo(path); }, {path, "has_depth"});
}

// ---------------------------------------------------------------------------------------------
// Dataset writer and reader

Rig TestRig() {
  Rig rig("test_rig");
  std::mt19937 rng(3);
  const int sizes[3][2] = {{64, 48}, {64, 48}, {32, 24}};
  for (int i = 0; i < 3; ++i) {
    const int w = sizes[i][0], h = sizes[i][1];
    RigCamera c{"cam" + std::to_string(i),
                PinholeCamera(w, h, 50.25 + i, 51.5 + i, (w - 1) / 2.0, (h - 1) / 2.0),
                RandomPose(rng)};
    rig.AddCamera(c);
  }
  return rig;
}

cv::Mat RandomImage(std::mt19937& rng, int w, int h, int type) {
  cv::Mat m(h, w, type);
  cv::RNG cv_rng(rng());
  if (type == CV_32FC1) {
    cv_rng.fill(m, cv::RNG::UNIFORM, 0.2, 5.0);
    m.at<float>(0, 0) = 0.f;  // no surface
  } else {
    cv_rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  }
  return m;
}

FrameSet MakeFrameSet(const Rig& rig, int64_t index, std::mt19937& rng, bool depth, bool masks) {
  FrameSet fs;
  fs.index = index;
  fs.timestamp_s = 100.0 + index / 29.97;
  // Deliberately not in rig order: the reader returns dataset camera order.
  for (int i : {2, 0, 1}) {
    const RigCamera& rc = rig.camera(CameraId{i});
    Frame f;
    f.camera = CameraId{i};
    f.camera_name = rc.name;
    f.frame_index = index;
    f.timestamp_s = fs.timestamp_s + 1e-4 * i;
    f.image = RandomImage(rng, rc.camera.width(), rc.camera.height(), CV_8UC3);
    if (depth && i == 0)
      f.depth = RandomImage(rng, rc.camera.width(), rc.camera.height(), CV_32FC1);
    if (masks) f.mask = RandomImage(rng, rc.camera.width(), rc.camera.height(), CV_8UC1);
    fs.frames.push_back(f);
  }
  return fs;
}

void ExpectRigEqual(const Rig& a, const Rig& b) {
  EXPECT_EQ(a.name(), b.name());
  ASSERT_EQ(a.num_cameras(), b.num_cameras());
  for (int i = 0; i < a.num_cameras(); ++i) {
    const RigCamera& x = a.cameras()[i];
    const RigCamera& y = b.cameras()[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.camera.width(), y.camera.width());
    EXPECT_EQ(x.camera.height(), y.camera.height());
    EXPECT_EQ(x.camera.K(), y.camera.K());
    EXPECT_EQ(x.world_from_cam.translation, y.world_from_cam.translation);
    EXPECT_LT(RotationAngleBetween(x.world_from_cam.rotation, y.world_from_cam.rotation),
              kRigRotationTolerance);
  }
}

class DatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = tmp_ + "/dataset";
    rig_ = TestRig();
  }
  // Writes `n` frames (depth on cam0, masks everywhere) and two pose streams.
  void WriteDataset(int n) {
    std::mt19937 rng(11);
    DatasetWriter w(root_, rig_, TestInfo());
    for (int i = 0; i < n; ++i) {
      sets_.push_back(MakeFrameSet(rig_, i, rng, true, true));
      w.Write(sets_.back());
    }
    PoseStream a{"world_from_hmd", {}}, b{"world_from_robot", {}};
    for (int i = 0; i < n; ++i) {
      a.poses.push_back({i, sets_[i].timestamp_s, RandomPose(rng)});
      if (i % 2 == 0) b.poses.push_back({i, sets_[i].timestamp_s, RandomPose(rng)});
    }
    for (size_t i = 0; i < a.poses.size(); ++i) w.AddPose(a.name, a.poses[i]);
    for (size_t i = 0; i < b.poses.size(); ++i) w.AddPose(b.name, b.poses[i]);
    poses_ = {a, b};
    w.Close();
  }
  const TempDir tmp_{"ds"};
  std::string root_;
  Rig rig_;
  std::vector<FrameSet> sets_;
  std::vector<PoseStream> poses_;
};

TEST_F(DatasetTest, WriteReadRoundTripIsBitExact) {
  WriteDataset(4);
  const DatasetReader r(root_);
  DatasetInfo expected = TestInfo();
  expected.num_frames = 4;
  expected.has_depth = true;
  expected.has_masks = true;
  expected.pose_streams = {"world_from_hmd", "world_from_robot"};
  ExpectInfoEqual(expected, r.info());
  ExpectRigEqual(rig_, r.rig());
  ASSERT_EQ(r.num_frames(), 4);
  DatasetReadOptions opt;
  opt.depth = opt.masks = true;
  for (int64_t i = 0; i < 4; ++i) {
    FrameSet got;
    r.Read(i, opt, &got);
    EXPECT_EQ(got.index, i);
    EXPECT_EQ(got.timestamp_s, sets_[i].Find("cam0")->timestamp_s);
    EXPECT_EQ(r.timestamp(i), got.timestamp_s);
    ASSERT_EQ(got.frames.size(), 3u);
    for (int c = 0; c < 3; ++c) {
      const Frame& g = got.frames[c];
      EXPECT_EQ(g.camera_name, "cam" + std::to_string(c));
      EXPECT_EQ(g.camera, CameraId{c});
      EXPECT_EQ(g.frame_index, i);
      const Frame& w = *sets_[i].Find(g.camera_name);
      EXPECT_EQ(g.timestamp_s, w.timestamp_s);
      EXPECT_TRUE(BitEqual(g.image, w.image)) << g.camera_name << " frame " << i;
      EXPECT_TRUE(BitEqual(g.depth, w.depth))
          << g.camera_name << " frame " << i;  // empty for cam1, cam2
      EXPECT_TRUE(BitEqual(g.mask, w.mask)) << g.camera_name << " frame " << i;
    }
  }
  for (const PoseStream& p : poses_) ExpectPoseStreamsIdentical(p, r.ReadPoses(p.name));

  FrameSet images_only;
  r.Read(1, DatasetReadOptions{}, &images_only);
  EXPECT_TRUE(images_only.frames[0].depth.empty());
  EXPECT_TRUE(images_only.frames[0].mask.empty());
  EXPECT_FALSE(images_only.frames[0].image.empty());
}

TEST_F(DatasetTest, LayoutAndFileNames) {
  WriteDataset(1);
  const DatasetReader r(root_);
  EXPECT_EQ(r.ImagePath("cam1", 12), root_ + "/cam1/image/000012.png");
  EXPECT_EQ(r.DepthPath("cam0", 3), root_ + "/cam0/depth/000003.pfm");
  EXPECT_EQ(r.MaskPath("cam2", 123456), root_ + "/cam2/mask/123456.png");
  for (const char* f :
       {"dataset.yaml", "rig.yaml", "cam0/timestamps.txt", "cam0/image/000000.png",
        "cam0/depth/000000.pfm", "cam2/mask/000000.png", "poses/world_from_hmd.txt"})
    EXPECT_TRUE(fs::exists(root_ + "/" + f)) << f;
  EXPECT_FALSE(fs::exists(root_ + "/cam1/depth"));
  const std::string ts = ReadTextFile(root_ + "/cam1/timestamps.txt");
  EXPECT_EQ(ts.rfind("# frame_index timestamp_s\n0 ", 0), 0u) << ts;
}

TEST_F(DatasetTest, InterruptedRecordingLeavesReadablePrefixAndDestructorCloses) {
  std::mt19937 rng(5);
  {
    DatasetWriter w(root_, rig_, TestInfo());
    EXPECT_EQ(DatasetReader(root_).num_frames(), 0);
    for (int i = 0; i < 3; ++i) {
      w.Write(MakeFrameSet(rig_, i, rng, false, false));
      EXPECT_EQ(w.frames_written(), i + 1);
      EXPECT_EQ(DatasetReader(root_).num_frames(), i + 1);  // before Close()
    }
    w.AddPose("world_from_hmd", {0, 0.0, RandomPose(rng)});
  }  // destructor closes
  const DatasetReader r(root_);
  EXPECT_EQ(r.num_frames(), 3);
  EXPECT_FALSE(r.info().has_depth);
  EXPECT_FALSE(r.info().has_masks);
  EXPECT_EQ(r.info().pose_streams, std::vector<std::string>{"world_from_hmd"});
  EXPECT_EQ(r.ReadPoses("world_from_hmd").poses.size(), 1u);
}

TEST_F(DatasetTest, WriterRejectsBadFramesNamingRootFrameAndCamera) {
  std::mt19937 rng(9);
  DatasetWriter w(root_, rig_, TestInfo());
  FrameSet fs = MakeFrameSet(rig_, 0, rng, false, false);

  FrameSet bad = fs;
  bad.frames[0].image = cv::Mat(12, 16, CV_8UC3, cv::Scalar::all(0));  // frames[0] is cam2 (32x24)
  ExpectInputError([&] { w.Write(bad); },
                   {root_ + ": frame 0, camera 'cam2': image is 16x12, expected 32x24"});
  bad = fs;
  bad.frames[1].image = cv::Mat(48, 64, CV_8UC1, cv::Scalar::all(0));
  ExpectInputError([&] { w.Write(bad); }, {root_, "frame 0", "camera 'cam0'", "CV_8UC3"});
  bad = fs;
  bad.frames[1].depth = cv::Mat(48, 64, CV_64FC1, cv::Scalar::all(0));
  ExpectInputError([&] { w.Write(bad); }, {root_, "frame 0", "camera 'cam0'", "depth", "CV_32FC1"});
  bad = fs;
  bad.frames[1].depth = cv::Mat(24, 32, CV_32FC1, cv::Scalar::all(0));
  ExpectInputError([&] { w.Write(bad); }, {root_, "frame 0", "camera 'cam0'", "depth is 32x24"});
  bad = fs;
  bad.frames[2].mask = cv::Mat(48, 64, CV_16UC1, cv::Scalar::all(0));
  ExpectInputError([&] { w.Write(bad); }, {root_, "frame 0", "camera 'cam1'", "mask", "CV_8UC1"});
  bad = fs;
  bad.frames[2].camera_name = "cam7";
  ExpectInputError([&] { w.Write(bad); }, {root_, "frame 0", "camera 'cam7'", "not in rig"});
  bad = fs;
  bad.frames.pop_back();
  ExpectInputError([&] { w.Write(bad); }, {root_, "frame 0", "camera 'cam1'", "missing"});
  bad = fs;
  bad.frames.push_back(fs.frames[0]);
  ExpectInputError([&] { w.Write(bad); }, {root_, "frame 0", "camera 'cam2'", "twice"});
  bad = fs;
  bad.index = 1;
  ExpectInputError([&] { w.Write(bad); }, {root_, "frame 1", "expected the next frame index, 0"});
  // Rejected sets wrote nothing; the valid one goes through and then index 0 is no longer next.
  EXPECT_FALSE(fs::exists(root_ + "/cam0/image/000000.png"));
  w.Write(fs);
  EXPECT_EQ(w.frames_written(), 1);
  ExpectInputError([&] { w.Write(fs); }, {root_, "frame 0", "expected the next frame index, 1"});
  w.Close();
  ExpectInputError([&] { w.Write(fs); }, {root_, "after Close"});
}

TEST_F(DatasetTest, WriterRejectsCameraNotInRig) {
  DatasetInfo info = TestInfo();
  info.cameras.push_back("cam9");
  ExpectInputError([&] { DatasetWriter w(root_, rig_, info); },
                   {root_, "cameras[3]", "'cam9'", "test_rig"});
  info.cameras = {"poses"};
  ExpectInputError([&] { DatasetWriter w(root_, rig_, info); }, {root_, "cameras[0]", "'poses'"});
  info = TestInfo();
  info.fps = 0;
  ExpectInputError([&] { DatasetWriter w(root_, rig_, info); }, {root_, "fps"});
}

TEST_F(DatasetTest, NonEmptyRootIsRefusedUnlessOverwrite) {
  WriteDataset(3);
  ExpectInputError([&] { DatasetWriter w(root_, rig_, TestInfo()); },
                   {root_, "not empty", "overwrite"});
  WriteBytes(root_ + "/notes.txt", "keep me");
  std::mt19937 rng(1);
  {
    DatasetWriter w(root_, rig_, TestInfo(), /*overwrite=*/true);
    w.Write(MakeFrameSet(rig_, 0, rng, false, false));
  }
  const DatasetReader r(root_);
  EXPECT_EQ(r.num_frames(), 1);
  EXPECT_FALSE(r.info().has_depth);
  EXPECT_FALSE(fs::exists(root_ + "/cam0/image/000001.png"));  // the old dataset's frames are gone
  EXPECT_FALSE(fs::exists(root_ + "/poses"));
  EXPECT_TRUE(fs::exists(root_ + "/notes.txt"));  // unrelated files are kept
}

TEST_F(DatasetTest, ReaderErrorsNameFileCameraAndFrame) {
  ExpectInputError([&] { DatasetReader r(root_); }, {root_, "not found"});
  fs::create_directories(root_);
  ExpectInputError([&] { DatasetReader r(root_); }, {root_ + "/dataset.yaml", "not found"});
  fs::remove_all(root_);

  WriteDataset(3);
  const std::string info_path = root_ + "/dataset.yaml";
  const std::string info_text = ReadTextFile(info_path);
  {  // missing field
    std::string t = info_text;
    const size_t p = t.find("fps:");
    t.erase(p, t.find('\n', p) - p + 1);
    WriteBytes(info_path, t);
    ExpectInputError([&] { DatasetReader r(root_); }, {info_path, "fps"});
  }
  {  // camera not in the rig
    std::string t = info_text;
    const std::string cams = "cameras: [\"cam0\", \"cam1\", \"cam2\"]";
    ASSERT_NE(t.find(cams), std::string::npos) << t;
    t.replace(t.find(cams), cams.size(), "cameras: [\"cam0\", \"cam5\"]");
    WriteBytes(info_path, t);
    ExpectInputError([&] { DatasetReader r(root_); },
                     {info_path, "cameras[1]", "'cam5'", root_ + "/rig.yaml"});
  }
  WriteBytes(info_path, info_text);

  const std::string ts_path = root_ + "/cam1/timestamps.txt";
  const std::string ts_text = ReadTextFile(ts_path);
  WriteBytes(ts_path, ts_text + "3 1.5\n");
  ExpectInputError([&] { DatasetReader r(root_); }, {ts_path, "has 4 frames", "num_frames: 3"});
  WriteBytes(ts_path, "# frame_index timestamp_s\n0 1\n2 3\n");
  ExpectInputError([&] { DatasetReader r(root_); }, {ts_path + ":3:", "frame index 2, expected 1"});
  WriteBytes(ts_path, "# frame_index timestamp_s\n0 1\n1 x\n");
  ExpectInputError([&] { DatasetReader r(root_); }, {ts_path + ":3:"});
  WriteBytes(ts_path, ts_text);

  const DatasetReader r(root_);
  FrameSet out;
  DatasetReadOptions all;
  all.depth = all.masks = true;
  ExpectInputError([&] { r.Read(3, all, &out); }, {root_, "frame 3", "out of range"});
  ExpectInputError([&] { r.ReadPoses("nope"); }, {info_path, "'nope'", "world_from_hmd"});

  // Image replaced by a smaller one.
  const std::string img = r.ImagePath("cam1", 1);
  ASSERT_TRUE(cv::imwrite(img, cv::Mat(10, 20, CV_8UC3, cv::Scalar::all(9))));
  ExpectInputError([&] { r.Read(1, all, &out); },
                   {img, "camera 'cam1'", "frame 1", "image is 20x10, expected 64x48"});
  // Missing image.
  fs::remove(img);
  ExpectInputError([&] { r.Read(1, all, &out); }, {img, "camera 'cam1'", "frame 1", "not found"});
  // Unreadable image.
  WriteBytes(img, "not a png");
  ExpectInputError([&] { r.Read(1, all, &out); },
                   {img, "camera 'cam1'", "frame 1", "cannot decode"});
  // Truncated depth.
  const std::string depth = r.DepthPath("cam0", 2);
  const std::string depth_bytes = ReadTextFile(depth);
  WriteBytes(depth, depth_bytes.substr(0, depth_bytes.size() / 2));
  ExpectInputError([&] { r.Read(2, all, &out); }, {depth, "truncated", "camera 'cam0'", "frame 2"});
  // Depth of the wrong size.
  WritePfm(depth, cv::Mat(3, 4, CV_32FC1, cv::Scalar(1)));
  ExpectInputError([&] { r.Read(2, all, &out); },
                   {depth, "camera 'cam0'", "frame 2", "depth is 4x3"});
  // Not asking for depth: the broken file is not touched.
  r.Read(2, DatasetReadOptions{}, &out);
  // Colour mask.
  const std::string mask = r.MaskPath("cam2", 0);
  ASSERT_TRUE(cv::imwrite(mask, cv::Mat(24, 32, CV_8UC3, cv::Scalar::all(1))));
  ExpectInputError([&] { r.Read(0, all, &out); }, {mask, "camera 'cam2'", "frame 0", "mask"});

  // Malformed pose file.
  const std::string pose_path = root_ + "/poses/world_from_robot.txt";
  WriteBytes(pose_path, ReadTextFile(pose_path) + "9 1 2 3\n");
  ExpectInputError([&] { r.ReadPoses("world_from_robot"); }, {pose_path + ":4:"});
}

}  // namespace
}  // namespace tp
