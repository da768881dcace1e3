// The per-triple chain on the rendered docking scene
// (datasets/synthetic/scenes/docking_remote.yaml), against the renderer's ground truth: static
// frames emit nothing; when the arm moves in, regions are emitted only where the image changed, and
// their points lie on the true surfaces; a frame set with a missing or malformed image is skipped,
// counted and named, and the stream goes on.
#include "acquisition/triple_pipeline.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <opencv2/imgproc.hpp>

#include "acquisition/acquisition_node.h"
#include "core/test_support.h"
#include "datasets/synthetic/renderer.h"
#include "datasets/synthetic/scene.h"

namespace tp::acq {
namespace {

const char* kScene = TP_SOURCE_DIR "/datasets/synthetic/scenes/docking_remote.yaml";

// Renders every camera of `triple` at time t with noise realisation `noise_frame`.
FrameSet RenderFrameSet(const Scene& scene, Renderer* renderer, const RectifiedTriple& rect,
                        double t, int64_t noise_frame, int64_t index) {
  renderer->SetTime(t);
  FrameSet fs;
  fs.index = index;
  fs.timestamp_s = t;
  RenderOptions ro;
  for (int k = 0; k <= rect.num_partners; ++k) {
    RenderOutput out;
    renderer->RenderCamera(rect.camera_names[k], noise_frame, ro, &out);
    Frame f;
    f.camera = rect.cameras[k];
    f.camera_name = rect.camera_names[k];
    f.frame_index = index;
    f.timestamp_s = t;
    f.image = out.image;
    fs.frames.push_back(f);
  }
  return fs;
}

TriplePipelineOptions TestOptions() {
  TriplePipelineOptions o;
  o.stereo.min_disparity = 40;  // the scene spans 0.6 .. 2.5 m: 45 .. 180 px
  o.stereo.num_disparities = 144;
  o.background_stereo.min_disparity = 40;
  o.background_stereo.num_disparities = 144;
  o.change.learn_frames = 3;
  return o;
}

class TriplePipelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = std::make_unique<Scene>(LoadScene(kScene));
    rig_ = scene_->MakeRig();
    renderer_ = std::make_unique<Renderer>(*scene_);
  }
  std::unique_ptr<Scene> scene_;
  Rig rig_;
  std::unique_ptr<Renderer> renderer_;
};

// An arbitrary wall-clock capture stamp (ns) for the frames handed to Process() by hand.
constexpr int64_t kStampBaseNs = 1'700'000'000'000'000'000;

// The arm is outside every view at t = 0 (it enters at about 0.5 s).
constexpr double kStaticTime = 0.0;
constexpr double kArmTime = 1.3;

TEST_F(TriplePipelineTest, StaticFramesEmitNothingAndTheBackgroundIsComputedOnce) {
  TriplePipeline p(rig_, rig_.triples()[0], TestOptions());
  RegionFrame out;
  int emitted_regions = 0, updates = 0;
  for (int i = 0; i < 7; ++i) {
    const FrameSet fs =
        RenderFrameSet(*scene_, renderer_.get(), p.rectification(), kStaticTime, i, i);
    const bool processed = p.Process(fs, &out, kStampBaseNs + i);
    EXPECT_EQ(processed, i >= 3) << "frame " << i;  // 3 learning frames
    EXPECT_EQ(out.capture_wall_ns, kStampBaseNs + i) << "frame " << i;
    emitted_regions += static_cast<int>(out.regions.size());
    updates += p.TakeBackgroundUpdate();
  }
  EXPECT_EQ(emitted_regions, 0);
  EXPECT_EQ(updates, 1);
  ASSERT_TRUE(p.background_ready());
  // Computed when the third learning frame (index 2) completed the background: its stamp.
  EXPECT_EQ(p.background().frame_index, 2);
  EXPECT_EQ(p.background().capture_wall_ns, kStampBaseNs + 2);
  // The background's points lie on the true surfaces: ray-cast from the reference camera.
  const PointRegion& bg = p.background();
  ASSERT_GT(bg.num_points(), 30000);
  renderer_->SetTime(kStaticTime);
  const Eigen::Vector3d c = p.rectification().ref_center;
  int within = 0, checked = 0;
  for (int i = 0; i < bg.num_points(); i += 37) {
    const Eigen::Vector3d x = bg.points[i].cast<double>();
    int id = 0;
    const double t = renderer_->CastRay(c, x - c, &id);  // true surface at c + t (x - c)
    if (!std::isfinite(t)) continue;
    ++checked;
    within += std::abs(1.0 / t - 1.0) < 0.01;  // depth within 1 %
  }
  std::printf("[measured] background: %d points, %d of %d sampled within 1 %% of the true depth\n",
              bg.num_points(), within, checked);
  // Background mode is the quality matcher; most of the view is well textured.
  // Measured 0.905 (2026-12-14); the bound leaves room for another CPU's kernel clone.
  EXPECT_GT(within, 0.85 * checked) << within << " of " << checked;
}

TEST_F(TriplePipelineTest, MovedObjectEmitsRegionsOnlyWhereItMovedOnTheTrueSurface) {
  TriplePipeline p(rig_, rig_.triples()[0], TestOptions());
  RegionFrame out;
  for (int i = 0; i < 3; ++i)
    p.Process(RenderFrameSet(*scene_, renderer_.get(), p.rectification(), kStaticTime, i, i), &out);
  ASSERT_TRUE(p.background_ready());
  const FrameSet moved =
      RenderFrameSet(*scene_, renderer_.get(), p.rectification(), kArmTime, 10, 10);
  ASSERT_TRUE(p.Process(moved, &out, kStampBaseNs + 10));
  ASSERT_FALSE(out.regions.empty());
  EXPECT_EQ(out.capture_wall_ns, kStampBaseNs + 10);
  // Where the image truly changed: noise-free renders of the background and of this frame, in the
  // reference camera, differing by more than 6 grey levels (shadows included: a real change).
  RenderOptions clean;
  clean.sensor_effects = false;
  const std::string ref = p.rectification().camera_names[0];
  RenderOutput a, b;
  renderer_->SetTime(kStaticTime);
  renderer_->RenderCamera(ref, 0, clean, &a);
  renderer_->SetTime(kArmTime);
  renderer_->RenderCamera(ref, 0, clean, &b);
  cv::Mat diff, ga, gb, changed;
  cv::cvtColor(a.image, ga, cv::COLOR_BGR2GRAY);
  cv::cvtColor(b.image, gb, cv::COLOR_BGR2GRAY);
  cv::absdiff(ga, gb, diff);
  // Dilated by the detector's closing radius plus a pixel for interpolation.
  cv::dilate(diff > 6, changed, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(7, 7)));
  const RigCamera& cam = rig_.camera(rig_.FindCamera(ref));
  int outside = 0, total = 0, on_surface = 0;
  for (const PointRegion& r : out.regions) {
    EXPECT_EQ(r.source, "t0");
    EXPECT_EQ(r.frame_index, 10);
    EXPECT_EQ(r.capture_wall_ns, kStampBaseNs + 10);  // every region carries its frame's stamp
    EXPECT_GT(r.region_id, 0u);
    for (int i = 0; i < r.num_points(); ++i) {
      const Eigen::Vector3d x = r.points[i].cast<double>();
      EXPECT_TRUE((r.points[i].array() >= r.box_min.array()).all() &&
                  (r.points[i].array() <= r.box_max.array()).all());
      Eigen::Vector2d px;
      ASSERT_TRUE(cam.camera.ProjectChecked(cam.cam_from_world() * x, &px));
      const int u = static_cast<int>(std::lround(px.x())),
                v = static_cast<int>(std::lround(px.y()));
      ++total;
      if (u < 0 || v < 0 || u >= changed.cols || v >= changed.rows || !changed.at<uint8_t>(v, u))
        ++outside;
      int id = 0;
      const double t = renderer_->CastRay(cam.center_in_world(), x - cam.center_in_world(), &id);
      on_surface += std::isfinite(t) && std::abs(1.0 / t - 1.0) < 0.01;
    }
  }
  std::printf(
      "[measured] %d points in %zu regions: %d outside the true change, %d on the surface (1 %%)\n",
      total, out.regions.size(), outside, on_surface);
  ASSERT_GT(total, 2000);
  // Only where it moved: at most 1 % of the points outside the true change (dilation margin,
  // median filter at the mask's edge).
  EXPECT_LT(outside, 0.01 * total) << outside << " of " << total;
  // On the true surface (depth within 1 %) for the great majority (fast mode, window 7).
  EXPECT_GT(on_surface, 0.85 * total) << on_surface << " of " << total;
}

TEST_F(TriplePipelineTest, BadFrameSetsAreSkippedCountedAndNamed) {
  TriplePipeline p(rig_, rig_.triples()[0], TestOptions());
  RegionFrame out;
  for (int i = 0; i < 3; ++i)
    p.Process(RenderFrameSet(*scene_, renderer_.get(), p.rectification(), kStaticTime, i, i), &out);
  FrameSet good = RenderFrameSet(*scene_, renderer_.get(), p.rectification(), kArmTime, 5, 5);
  // A partner's frame missing.
  FrameSet missing = good;
  missing.frames.erase(missing.frames.begin() + 1);
  EXPECT_FALSE(p.Process(missing, &out));
  EXPECT_TRUE(out.regions.empty());
  EXPECT_THAT(p.stats().last_skip_reason, ::testing::HasSubstr("cam2"));
  // An image of the wrong size, and an empty (corrupt) one.
  FrameSet small = good;
  cv::resize(good.frames[2].image, small.frames[2].image, cv::Size(320, 240));
  EXPECT_FALSE(p.Process(small, &out));
  EXPECT_THAT(p.stats().last_skip_reason,
              ::testing::AllOf(::testing::HasSubstr("cam1"), ::testing::HasSubstr("320x240")));
  FrameSet empty = good;
  empty.frames[0].image = cv::Mat();
  EXPECT_FALSE(p.Process(empty, &out));
  EXPECT_THAT(p.stats().last_skip_reason, ::testing::HasSubstr("cam0"));
  EXPECT_EQ(p.stats().frames_skipped, 3);
  // The stream goes on: the next good frame set is processed and emits the arm.
  EXPECT_TRUE(p.Process(good, &out));
  EXPECT_FALSE(out.regions.empty());
}

TEST_F(TriplePipelineTest, GivenBackgroundFrameSetsReplaceLearning) {
  TriplePipeline p(rig_, rig_.triples()[0], TestOptions());
  std::vector<FrameSet> background;
  background.reserve(2);
  for (int i = 0; i < 2; ++i)
    background.push_back(
        RenderFrameSet(*scene_, renderer_.get(), p.rectification(), kStaticTime, 100 + i, i));
  p.SetBackground(background);
  EXPECT_TRUE(p.background_ready());
  EXPECT_EQ(p.background().capture_wall_ns, 0);  // given frame sets: capture unknown
  EXPECT_TRUE(p.TakeBackgroundUpdate());
  RegionFrame out;
  // The very first stream frame is processed (no learning), and a static one emits nothing.
  EXPECT_TRUE(p.Process(
      RenderFrameSet(*scene_, renderer_.get(), p.rectification(), kStaticTime, 7, 7), &out));
  EXPECT_TRUE(out.regions.empty());
  EXPECT_TRUE(
      p.Process(RenderFrameSet(*scene_, renderer_.get(), p.rectification(), kArmTime, 8, 8), &out));
  EXPECT_FALSE(out.regions.empty());
  EXPECT_EQ(p.stats().learning_frames, 0);
  // A background frame set lacking a camera is named.
  FrameSet broken = background[0];
  broken.frames.pop_back();
  TriplePipeline q(rig_, rig_.triples()[0], TestOptions());
  EXPECT_THAT(InputErrorMessage([&] { q.SetBackground({broken}); }),
              ::testing::AllOf(::testing::HasSubstr("background frame set 0"),
                               ::testing::HasSubstr("cam1")));
}

TEST(TriplePipelineErrors, TripleNotInRig) {
  const Scene scene = LoadScene(kScene);
  const Rig rig = scene.MakeRig();
  Triple bad = rig.triples()[0];
  bad.partners[1] = CameraId{42};
  EXPECT_THAT(InputErrorMessage([&] { TriplePipeline p(rig, bad); }), ::testing::HasSubstr("42"));
}

// A source that serves pre-rendered frame sets, as fast as asked.
class VectorSource : public FrameSource {
 public:
  VectorSource(Rig rig, std::vector<FrameSet> sets)
      : rig_(std::move(rig)), sets_(std::move(sets)) {}
  const Rig& rig() const override { return rig_; }
  double fps() const override { return 10; }
  bool Next(FrameSet* out) override {
    if (next_ >= sets_.size()) return false;
    *out = sets_[next_++];
    ++stats_.delivered;
    returned_ns.push_back(WallClockNs());  // the last moment before the node has the frame set
    return true;
  }
  std::vector<int64_t> returned_ns;  // per frame set, in order (index = frame index here)
  FrameSourceStats stats() const override { return stats_; }
  std::string Describe() const override { return "vector source"; }

 private:
  Rig rig_;
  std::vector<FrameSet> sets_;
  size_t next_ = 0;
  FrameSourceStats stats_;
};

// Records what the node sends.
class RecordingSink : public RegionSink {
 public:
  void PublishRig(const Rig&) override { ++rigs; }
  void PublishBackground(const PointRegion& b) override {
    std::lock_guard<std::mutex> l(mu);
    backgrounds.push_back(b.source);
  }
  void PublishRegions(const RegionFrame& f) override {
    const int64_t now = WallClockNs();
    std::lock_guard<std::mutex> l(mu);
    frames.push_back(f.frame_index);
    regions += static_cast<int>(f.regions.size());
    Stamps st{f.frame_index, f.capture_wall_ns, now, true};
    for (const PointRegion& r : f.regions)
      st.regions_agree &= r.capture_wall_ns == f.capture_wall_ns;
    stamps.push_back(st);
  }
  struct Stamps {
    int64_t frame_index, capture_wall_ns, published_ns;
    bool regions_agree;  // every region carries the frame's stamp
  };
  std::vector<Stamps> stamps;
  void PublishStatus(const NodeStatus&) override { ++statuses; }
  std::mutex mu;
  std::atomic<int> rigs{0}, statuses{0};
  std::vector<std::string> backgrounds;
  std::vector<int64_t> frames;
  int regions = 0;
};

TEST_F(TriplePipelineTest, NodeRunsTriplesAndNamesUnknownTriples) {
  // Two triples from one source, every frame processed (no dropping for offline replay).
  TriplePipeline probe(rig_, rig_.triples()[0], TestOptions());
  std::vector<FrameSet> sets;
  for (int i = 0; i < 4; ++i) {
    FrameSet fs;
    fs.index = i;
    const double t = i < 3 ? kStaticTime : kArmTime;
    renderer_->SetTime(t);
    for (const RigCamera& c : rig_.cameras()) {
      RenderOutput o;
      renderer_->RenderCamera(c.name, i, RenderOptions{}, &o);
      Frame f;
      f.camera_name = c.name;
      f.frame_index = i;
      f.image = o.image;
      fs.frames.push_back(f);
    }
    sets.push_back(fs);
  }
  VectorSource source(rig_, sets);
  RecordingSink sink;
  NodeOptions no;
  no.pipeline = TestOptions();
  no.pipeline.background_points = false;
  no.triples = {"t0", "t1"};
  no.drop_when_full = false;
  no.progress = false;
  AcquisitionNode node(&source, &sink, no);
  const NodeReport report = node.Run();
  EXPECT_EQ(report.frames_read, 4);
  ASSERT_EQ(report.triples.size(), 2u);
  for (const TripleReport& t : report.triples) {
    EXPECT_EQ(t.learning, 3) << t.name;
    EXPECT_EQ(t.processed, 1) << t.name;
    EXPECT_EQ(t.dropped, 0) << t.name;
  }
  EXPECT_EQ(sink.rigs, 1);
  EXPECT_EQ(sink.frames.size(), 2u);  // frame 3 from each triple
  EXPECT_GT(sink.regions, 0);
  EXPECT_GE(sink.statuses, 2);  // the final status of each triple
  // The capture stamp lies between the source handing the frame set over and the sink getting
  // its regions (both read from the same WallClockNs; integer ns, so no tolerance is needed).
  ASSERT_EQ(source.returned_ns.size(), 4u);
  ASSERT_EQ(sink.stamps.size(), 2u);
  for (const RecordingSink::Stamps& st : sink.stamps) {
    ASSERT_EQ(st.frame_index, 3);
    EXPECT_GE(st.capture_wall_ns, source.returned_ns[3]);
    EXPECT_LE(st.capture_wall_ns, st.published_ns);
    EXPECT_TRUE(st.regions_agree);
  }
  NodeOptions bad = no;
  bad.triples = {"t9"};
  VectorSource s2(rig_, {});
  EXPECT_THAT(InputErrorMessage([&] { AcquisitionNode n(&s2, &sink, bad); }),
              ::testing::AllOf(::testing::HasSubstr("t9"), ::testing::HasSubstr("t0")));
}

TEST(OptionsCheckTest, PipelineAndNodeOptionsNameTheField) {
  using ::testing::HasSubstr;
  EXPECT_NO_THROW(TriplePipelineOptions().Check());
  EXPECT_NO_THROW(PipelineOptionsFor(StereoMode::kQuality).Check());
  EXPECT_NO_THROW(NodeOptions().Check());

  TriplePipelineOptions o;
  o.min_depth_m = NAN;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }),
              HasSubstr("TriplePipelineOptions.min_depth_m"));
  o = {};
  o.max_depth_m = 0.1;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }),
              HasSubstr("TriplePipelineOptions.max_depth_m = 0.1"));
  o = {};
  o.point_stride = 0;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }),
              HasSubstr("TriplePipelineOptions.point_stride = 0"));
  o = {};
  o.background_stride = 0;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }),
              HasSubstr("TriplePipelineOptions.background_stride = 0"));
  // Nested options are checked too.
  o = {};
  o.background_stereo.window = 4;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }), HasSubstr("StereoOptions.window = 4"));
  o = {};
  o.rectify.focal_scale = 0;
  EXPECT_THAT(InputErrorMessage([&] { o.Check(); }), HasSubstr("RectifyOptions.focal_scale"));
  o = {};
  o.point_stride = -1;
  const Scene scene = LoadScene(kScene);
  const Rig rig = scene.MakeRig();
  EXPECT_THAT(InputErrorMessage([&] { TriplePipeline p(rig, rig.triples()[0], o); }),
              HasSubstr("TriplePipelineOptions.point_stride = -1"));

  NodeOptions no;
  no.queue_depth = 0;
  EXPECT_THAT(InputErrorMessage([&] { no.Check(); }), HasSubstr("NodeOptions.queue_depth = 0"));
  no = {};
  no.status_period_s = NAN;
  EXPECT_THAT(InputErrorMessage([&] { no.Check(); }), HasSubstr("NodeOptions.status_period_s"));
  no = {};
  no.triples = {"t0", ""};
  EXPECT_THAT(InputErrorMessage([&] { no.Check(); }), HasSubstr("NodeOptions.triples[1]"));
  no = {};
  no.pipeline.min_depth_m = -1;
  EXPECT_THAT(InputErrorMessage([&] { no.Check(); }),
              HasSubstr("TriplePipelineOptions.min_depth_m"));
  no = {};
  no.queue_depth = -3;
  VectorSource source(rig, {});
  RecordingSink sink;
  EXPECT_THAT(InputErrorMessage([&] { AcquisitionNode n(&source, &sink, no); }),
              HasSubstr("NodeOptions.queue_depth = -3"));
}

}  // namespace
}  // namespace tp::acq
