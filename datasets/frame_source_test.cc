#include "datasets/frame_source.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/check.h"
#include "core/test_support.h"
#include "datasets/synthetic/renderer.h"
#include "datasets/synthetic/scene.h"

namespace tp {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

std::shared_ptr<const Scene> SmallScene(int frames) {
  auto scene =
      std::make_shared<Scene>(LoadScene(std::string(TP_SCENES_DIR) + "/docking_remote.yaml"));
  scene->num_frames = frames;
  return scene;
}

// Renders a few frames of the remote scene into a dataset and returns its root.
std::string WriteSmallDataset(int frames) {
  std::string root = testing::MakeTempDir("tp_frame_source") + "/ds";
  SyntheticFrameSource source(SmallScene(frames));
  DatasetInfo info;
  info.name = "small";
  info.fps = source.fps();
  for (const RigCamera& c : source.rig().cameras()) info.cameras.push_back(c.name);
  DatasetWriter writer(root, source.rig(), info);
  FrameSet set;
  while (source.Next(&set)) writer.Write(set);
  writer.Close();
  return root;
}

TEST(SyntheticFrameSourceTest, DeliversEveryFrameWithGroundTruth) {
  SyntheticFrameSource source(SmallScene(3));
  EXPECT_EQ(source.rig().num_cameras(), 7);
  FrameSet set;
  int n = 0;
  while (source.Next(&set)) {
    ASSERT_EQ(set.frames.size(), 7u);
    EXPECT_EQ(set.index, n);
    EXPECT_DOUBLE_EQ(set.timestamp_s, n / 10.0);
    for (const Frame& f : set.frames) {
      EXPECT_EQ(f.image.size(), cv::Size(640, 480));
      EXPECT_EQ(f.image.type(), CV_8UC3);
      EXPECT_EQ(f.depth.type(), CV_32FC1);
      EXPECT_EQ(f.mask.type(), CV_8UC1);
    }
    ++n;
  }
  EXPECT_EQ(n, 3);
  EXPECT_EQ(source.stats().delivered, 3);
  EXPECT_GT(source.rays(), 3 * 7 * 640 * 480);
}

TEST(RecordedFrameSourceTest, ReplaysWhatWasRecordedAndSurvivesABadFrame) {
  const std::string root = WriteSmallDataset(4);
  SyntheticFrameSource truth(SmallScene(4));
  std::vector<FrameSet> expected(4);
  for (auto& s : expected) ASSERT_TRUE(truth.Next(&s));

  {
    RecordedFrameSource replay(root);
    FrameSet set;
    int n = 0;
    while (replay.Next(&set)) {
      ASSERT_EQ(set.frames.size(), 7u);
      for (size_t c = 0; c < 7; ++c)
        EXPECT_EQ(cv::norm(set.frames[c].image, expected[n].frames[c].image, cv::NORM_INF), 0)
            << n << "/" << c;
      ++n;
    }
    EXPECT_EQ(n, 4);
  }
  // Corrupt frame 2 of cam3: the stream skips that set, counts it, and goes on to frame 3.
  const std::string bad = root + "/cam3/image/000002.png";
  ASSERT_TRUE(fs::exists(bad));
  { std::ofstream(bad, std::ios::trunc) << "not a png"; }
  RecordedFrameSource replay(root);
  FrameSet set;
  std::vector<int64_t> seen;
  while (replay.Next(&set)) seen.push_back(set.index);
  EXPECT_EQ(seen, (std::vector<int64_t>{0, 1, 3}));
  EXPECT_EQ(replay.stats().skipped, 1);
  EXPECT_EQ(replay.stats().delivered, 3);
  EXPECT_THAT(replay.stats().last_error, AllOf(HasSubstr("cam3"), HasSubstr("000002.png")));
}

TEST(RecordedFrameSourceTest, SeeksLoopsAndRejectsBadRanges) {
  const std::string root = WriteSmallDataset(3);
  RecordedSourceOptions opts;
  opts.loop = true;
  RecordedFrameSource replay(root, opts);
  FrameSet set;
  replay.Seek(2);
  ASSERT_TRUE(replay.Next(&set));
  EXPECT_EQ(set.index, 2);
  ASSERT_TRUE(replay.Next(&set));  // loops back to the start
  EXPECT_EQ(set.index, 0);
  EXPECT_THROW(replay.Seek(3), InputError);
  RecordedSourceOptions bad;
  bad.start_frame = 5;
  try {
    RecordedFrameSource r(root, bad);
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr(root), HasSubstr("frame range")));
  }
}

// Preloading and decoding ahead deliver exactly what plain reading does, in the same order,
// looping over a sub-range, with a corrupt frame skipped and counted on each pass, and a Seek
// honoured; the preloaded copy is the caller's own (changing it leaves the next pass intact).
TEST(RecordedFrameSourceTest, PreloadAndDecodeAheadDeliverWhatReadingDoes) {
  const std::string root = WriteSmallDataset(4);
  { std::ofstream(root + "/cam5/image/000002.png", std::ios::trunc) << "not a png"; }
  struct Delivered {
    std::vector<int64_t> index;
    std::vector<cv::Mat> cam0;
    FrameSourceStats stats;
    size_t preloaded_bytes = 0;
  };
  auto play = [&](bool preload, bool ahead) {
    RecordedSourceOptions o;
    o.start_frame = 1;
    o.loop = true;
    o.preload = preload;
    o.decode_ahead = ahead;
    RecordedFrameSource source(root, o);
    Delivered d;
    FrameSet set;
    for (int i = 0; i < 5; ++i) {
      if (i == 4) source.Seek(3);
      EXPECT_TRUE(source.Next(&set));
      d.index.push_back(set.index);
      EXPECT_EQ(set.frames.size(), 7u);
      for (const Frame& f : set.frames) EXPECT_EQ(f.frame_index, set.index);
      d.cam0.push_back(set.frames[0].image.clone());
      set.frames[0].image.setTo(cv::Scalar::all(7));  // the caller's buffer, not the source's
    }
    d.stats = source.stats();
    d.preloaded_bytes = source.preloaded_bytes();
    return d;
  };
  const Delivered plain = play(false, false);
  // Frames 1..3 looped, frame 2 skipped each pass, then the seek to 3.
  EXPECT_EQ(plain.index, (std::vector<int64_t>{1, 3, 1, 3, 3}));
  EXPECT_EQ(plain.stats.skipped, 2);
  EXPECT_EQ(plain.preloaded_bytes, 0u);
  for (bool preload : {true, false}) {
    const Delivered d = play(preload, !preload);
    EXPECT_EQ(d.index, plain.index) << (preload ? "preload" : "decode ahead");
    EXPECT_EQ(d.stats.delivered, plain.stats.delivered);
    EXPECT_EQ(d.stats.skipped, plain.stats.skipped);
    EXPECT_THAT(d.stats.last_error, AllOf(HasSubstr("cam5"), HasSubstr("000002.png")));
    for (size_t i = 0; i < d.cam0.size(); ++i)
      EXPECT_EQ(cv::norm(d.cam0[i], plain.cam0[i], cv::NORM_INF), 0) << i;
    // Two readable frame sets of 7 BGR 640x480 images.
    EXPECT_EQ(d.preloaded_bytes, preload ? 2u * 7 * 640 * 480 * 3 : 0u);
  }
}

TEST(VideoCaptureFrameSourceTest, ReadsAVideoFileAndSkipsWrongSizedFrames) {
  const std::string dir = testing::MakeTempDir("tp_video");
  const std::string path = dir + "/clip.avi";
  {
    cv::VideoWriter writer(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, cv::Size(64, 48));
    ASSERT_TRUE(writer.isOpened()) << "OpenCV cannot write MJPG/AVI here";
    for (int i = 0; i < 5; ++i)
      writer.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(40 * i, 100, 200)));
  }
  Rig rig("video");
  rig.AddCamera({"cam", PinholeCamera(64, 48, 60, 60, 31.5, 23.5), Rigid3d()});
  VideoCaptureFrameSource source(rig, {{path}});
  FrameSet set;
  int n = 0;
  while (source.Next(&set)) {
    ASSERT_EQ(set.frames.size(), 1u);
    // MJPG is lossy: the flat colour comes back within a few grey levels.
    EXPECT_NEAR(cv::mean(set.frames[0].image)[0], 40 * n, 4.0) << n;
    ++n;
  }
  EXPECT_EQ(n, 5);

  // A rig camera whose size differs from the video: every frame is skipped and counted.
  Rig wrong("video");
  wrong.AddCamera({"cam", PinholeCamera(640, 480, 600, 600, 319.5, 239.5), Rigid3d()});
  VideoCaptureFrameSource mismatched(wrong, {{path}, 3});
  EXPECT_FALSE(mismatched.Next(&set));
  EXPECT_EQ(mismatched.stats().skipped, 3);
  EXPECT_THAT(mismatched.stats().last_error,
              AllOf(HasSubstr("cam"), HasSubstr("64x48"), HasSubstr("640x480")));
}

TEST(VideoCaptureFrameSourceTest, ErrorsNameTheCameraAndSpec) {
  Rig rig("video");
  rig.AddCamera({"left", PinholeCamera(64, 48, 60, 60, 31.5, 23.5), Rigid3d()});
  try {
    VideoCaptureFrameSource s(rig, {{"/nonexistent/video.avi"}});
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("left"), HasSubstr("/nonexistent/video.avi")));
  }
  EXPECT_THROW(VideoCaptureFrameSource(rig, {{"a", "b"}}), InputError);
}

TEST(OptionsCheckTest, FrameSourceOptionsNameTheField) {
  EXPECT_NO_THROW(RecordedSourceOptions().Check());
  EXPECT_NO_THROW(VideoSourceOptions().Check());
  EXPECT_NO_THROW(SyntheticSourceOptions().Check());
  EXPECT_NO_THROW(RenderOptions().Check());

  RecordedSourceOptions rec;
  rec.speed = 0;
  EXPECT_THAT(InputErrorMessage([&] { rec.Check(); }),
              HasSubstr("RecordedSourceOptions.speed = 0"));
  rec = {};
  rec.speed = NAN;
  EXPECT_THAT(InputErrorMessage([&] { rec.Check(); }), HasSubstr("RecordedSourceOptions.speed"));
  rec = {};
  rec.start_frame = -2;
  EXPECT_THAT(InputErrorMessage([&] { rec.Check(); }),
              HasSubstr("RecordedSourceOptions.start_frame = -2"));
  rec = {};
  rec.start_frame = 4;
  rec.end_frame = 4;
  EXPECT_THAT(InputErrorMessage([&] { rec.Check(); }),
              HasSubstr("RecordedSourceOptions.end_frame = 4"));
  // The source checks its options.
  const std::string root = WriteSmallDataset(1);
  rec = {};
  rec.speed = -1;
  EXPECT_THAT(InputErrorMessage([&] { RecordedFrameSource r(root, rec); }),
              HasSubstr("RecordedSourceOptions.speed = -1"));

  VideoSourceOptions video;
  video.specs = {"0", ""};
  EXPECT_THAT(InputErrorMessage([&] { video.Check(); }), HasSubstr("VideoSourceOptions.specs[1]"));
  video = {};
  video.max_consecutive_failures = 0;
  EXPECT_THAT(InputErrorMessage([&] { video.Check(); }),
              HasSubstr("VideoSourceOptions.max_consecutive_failures = 0"));

  RenderOptions render;
  render.antialias = 9;
  EXPECT_THAT(InputErrorMessage([&] { render.Check(); }), HasSubstr("RenderOptions.antialias = 9"));
}

}  // namespace
}  // namespace tp
