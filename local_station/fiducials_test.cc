#include "local_station/fiducials.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

#include "core/check.h"
#include "core/stats.h"
#include "core/test_support.h"
#include "datasets/synthetic/renderer.h"
#include "local_station/fiducials_peer.h"

namespace tp::station {
namespace {

using ::testing::HasSubstr;

// Tolerances. Centroid bounds are in pixels of the 640x480 head camera.
// The acceptance bound for a detected fiducial centroid against the projection of the rendered
// marker centre, unoccluded and without shadows (the renderer's own colour-centroid test uses the
// same).
constexpr double kCentroidTolPx = 0.3;
// With the scene's hard shadows on, the other hand's shadow darkens part of a marker now and then;
// the chroma-weighted centroid moves towards the lit part. Measured worst 2.07 px (frame 79;
// without shadows the same frame gives 0.10 px); the bound adds ~20 %.
constexpr double kShadowedCentroidTolPx = 2.5;
// Most frames have no shadow on a marker: measured 95th percentile of the per-frame worst error
// 0.21 px.
constexpr double kShadowedP95TolPx = 0.3;
// Brightness scaled by 0.4 or 1.5 (saturating): fewer edge pixels pass the thresholds, or the
// dominant channel clips; the ratio test keeps both. Measured worst 0.21 px (x0.4) and 0.20 px
// (x1.5) on shadow-free frames, so the shadow-free bound holds.
constexpr double kLightingTolPx = kCentroidTolPx;
// Drawn targets (exact-coverage squares, 8-bit quantised): the centroid is exact up to the rounding
// of the edge pixels' weights, measured up to 0.018 px.
constexpr double kDrawnTolPx = 0.03;

// The OpenCV peers (fiducials_peer.h: binary inRange masks, unweighted contour-moment centroids)
// against ours and the truth, on the shadowed sequence where all four markers are unoccluded
// (488 markers). The two centroids differ by definition: ours weights each pixel by its chroma,
// the peer counts every pixel inside its thresholds once, so the anti-aliased rim and shadowed
// parts pull them apart. Measured (BGR / HSV peer): ours vs peer median 0.047 / 0.044, p95
// 0.161 / 0.122 px, so the p95 bound 0.2 px adds ~25 %. The per-marker worst is the shadowed
// frame 79, where ours moves 2.07 px towards the lit part (see kShadowedCentroidTolPx) and the
// binary peer only 0.45: 1.69 / 1.70 px apart; the bound adds ~20 %.
constexpr double kPeerAgreementP95TolPx = 0.2;
constexpr double kPeerAgreementTolPx = 2.0;
// The peers against the truth: measured p95 0.216 / 0.212 px, held to the bound ours meets
// (kShadowedP95TolPx); worst 0.454 / 0.396 px, bound +20 %.
constexpr double kPeerShadowedCentroidTolPx = 0.55;

constexpr int kTargetId = 10;

const Scene& HeadScene() {
  static const Scene scene = LoadScene(std::string(TP_SCENES_DIR) + "/headcam_docking.yaml");
  return scene;
}

// One rendered head-camera frame with the truth of each fiducial.
struct TruthFrame {
  int frame = 0;
  cv::Mat image, mask;
  std::array<Eigen::Vector2d, 4> truth;  // projections of the rendered marker centres, pixels
  std::array<bool, 4> clean{};           // wholly in the image and unoccluded (per the mask)
  bool AllClean() const { return clean[0] && clean[1] && clean[2] && clean[3]; }
};

void ComputeTruth(const Scene& scene, TruthFrame* f) {
  const double t = scene.TimeOfFrame(f->frame);
  const PinholeCamera& cam = scene.camera("hmd").camera;
  const Rigid3d hmd_from_world = scene.WorldFrom("hmd", t).Inverse();
  for (int i = 0; i < 4; ++i) {
    const Marker& m = scene.markers[i];
    const Eigen::Vector3d p = hmd_from_world * (scene.WorldFrom(m.frame, t) * m.center);
    f->clean[i] = false;
    if (!cam.ProjectChecked(p, &f->truth[i])) continue;
    // A window of 1.5 marker sizes around the centre, inside the image, that sees only the marker
    // and the black target (the criterion of the renderer's own centroid test).
    const Eigen::Vector2d& px = f->truth[i];
    const double half = 0.75 * m.size * cam.fx() / p.z() + 3;
    const int u0 = static_cast<int>(px.x() - half), u1 = static_cast<int>(px.x() + half);
    const int v0 = static_cast<int>(px.y() - half), v1 = static_cast<int>(px.y() + half);
    if (u0 < 0 || v0 < 0 || u1 >= cam.width() || v1 >= cam.height()) continue;
    bool clean = true;
    for (int v = v0; v <= v1 && clean; ++v)
      for (int u = u0; u <= u1; ++u) {
        const int id = f->mask.at<uint8_t>(v, u);
        if (id != m.object_id && id != kTargetId) clean = false;
      }
    f->clean[i] = clean;
  }
}

TruthFrame RenderFrame(Renderer& renderer, int frame, const RenderOptions& options) {
  renderer.SetTime(renderer.scene().TimeOfFrame(frame));
  RenderOutput out;
  renderer.RenderCamera("hmd", frame, options, &out);
  TruthFrame f;
  f.frame = frame;
  f.image = out.image;
  f.mask = out.mask;
  ComputeTruth(renderer.scene(), &f);
  return f;
}

// The whole 160-frame sequence with the scene's shadows and sensor noise. CTest runs each test in
// its own process, and six tests use the sequence, so the first process to need it renders it
// (~8 s alone, ~30 s under the suite's load) and leaves the images and masks as PNG (lossless) in
// a cache directory beside the test binary (in the build tree); the others read them back. The
// directory is keyed by this binary's modification time and size and by the scene file's text, so
// a rebuilt renderer or an edited scene never reads a stale cache (and a new cache removes the
// stale ones). It is written under a private name and renamed into place, so a process never reads
// a half-written cache. The truth is recomputed from the mask either way.
std::string SequenceCacheDir() {
  namespace fs = std::filesystem;
  struct stat st {};
  const bool have_exe = ::stat("/proc/self/exe", &st) == 0;
  const std::string scene_path = std::string(TP_SCENES_DIR) + "/headcam_docking.yaml";
  std::ifstream in(scene_path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!have_exe || text.empty()) return "";
  const size_t key = std::hash<std::string>()(text + "|" + std::to_string(st.st_mtime) + "|" +
                                              std::to_string(st.st_size));
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return "";
  return (exe.parent_path() / ("tp_fiducials_sequence_" + std::to_string(key))).string();
}

const std::vector<TruthFrame>& Sequence() {
  static const std::vector<TruthFrame> frames = [] {
    namespace fs = std::filesystem;
    const int n = HeadScene().num_frames;
    const std::string dir = SequenceCacheDir();
    auto name = [](const std::string& d, int i, const char* what) {
      return d + "/" + std::to_string(i) + "_" + what + ".png";
    };
    std::vector<TruthFrame> v;
    v.reserve(n);
    if (!dir.empty() && fs::exists(dir + "/complete")) {
      for (int i = 0; i < n; ++i) {
        TruthFrame f;
        f.frame = i;
        f.image = cv::imread(name(dir, i, "image"), cv::IMREAD_UNCHANGED);
        f.mask = cv::imread(name(dir, i, "mask"), cv::IMREAD_UNCHANGED);
        if (f.image.empty() || f.mask.empty()) break;  // damaged: render instead
        ComputeTruth(HeadScene(), &f);
        v.push_back(f);
      }
      if (static_cast<int>(v.size()) == n) return v;
      v.clear();
    }
    Renderer renderer(HeadScene());
    for (int i = 0; i < n; ++i) v.push_back(RenderFrame(renderer, i, RenderOptions{}));
    if (!dir.empty()) {
      const std::string tmp = dir + ".tmp" + std::to_string(::getpid());
      std::error_code ec;
      fs::create_directories(tmp, ec);
      bool ok = !ec;
      const std::vector<int> png = {cv::IMWRITE_PNG_COMPRESSION, 1};
      for (int i = 0; ok && i < n; ++i)
        ok = cv::imwrite(name(tmp, i, "image"), v[i].image, png) &&
             cv::imwrite(name(tmp, i, "mask"), v[i].mask, png);
      if (ok) ok = static_cast<bool>(std::ofstream(tmp + "/complete") << "ok\n");
      if (!ok || (fs::rename(tmp, dir, ec), ec)) {
        fs::remove_all(tmp, ec);  // another process won
      } else {
        const fs::path parent = fs::path(dir).parent_path(), mine = fs::path(dir).filename();
        for (const auto& e : fs::directory_iterator(parent, ec)) {
          const std::string n = e.path().filename().string();
          if (n.rfind("tp_fiducials_sequence_", 0) == 0 && e.path().filename() != mine &&
              n.find(".tmp") == std::string::npos)
            fs::remove_all(e.path(), ec);  // a stale cache of an older binary or scene
        }
      }
    }
    return v;
  }();
  return frames;
}

// The blob of `list` nearest to `p`, or null.
const ColorBlob* NearestBlob(const std::vector<ColorBlob>& list, const Eigen::Vector2d& p) {
  const ColorBlob* best = nullptr;
  for (const ColorBlob& b : list)
    if (best == nullptr || (b.centroid - p).norm() < (best->centroid - p).norm()) best = &b;
  return best;
}

// ---------------------------------------------------------------------------------------------------
// Drawn targets: squares with exact pixel coverage on black, so weighted centroids are known
// exactly.

// Adds an axis-aligned square of side `side` centred on `c` (sub-pixel), colour `bgr` times
// coverage.
void PaintSquare(cv::Mat* image, const Eigen::Vector2d& c, double side, const cv::Vec3d& bgr) {
  const double h = side / 2;
  auto overlap = [](double a0, double a1, double b0, double b1) {
    return std::max(0.0, std::min(a1, b1) - std::max(a0, b0));
  };
  for (int v = static_cast<int>(std::floor(c.y() - h)) - 1;
       v <= static_cast<int>(std::ceil(c.y() + h)) + 1; ++v)
    for (int u = static_cast<int>(std::floor(c.x() - h)) - 1;
         u <= static_cast<int>(std::ceil(c.x() + h)) + 1; ++u) {
      if (u < 0 || v < 0 || u >= image->cols || v >= image->rows) continue;
      const double cov = overlap(u - 0.5, u + 0.5, c.x() - h, c.x() + h) *
                         overlap(v - 0.5, v + 0.5, c.y() - h, c.y() + h);
      if (cov <= 0) continue;
      cv::Vec3b& px = image->at<cv::Vec3b>(v, u);
      for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<uint8_t>(px[k] + bgr[k] * cov);
    }
}

const cv::Vec3d kGreen(30, 200, 30), kRed(30, 30, 200);

// The corners of a 120 x 80 px target centred on `c` and rotated by `angle` (radians, image
// coordinates), in the fiducial order: 0 top-left (green), then counter-clockwise on screen.
std::array<Eigen::Vector2d, 4> TargetCorners(const Eigen::Vector2d& c, double angle = 0) {
  const std::array<Eigen::Vector2d, 4> local = {Eigen::Vector2d(-60, -40), Eigen::Vector2d(-60, 40),
                                                Eigen::Vector2d(60, 40), Eigen::Vector2d(60, -40)};
  const double ca = std::cos(angle), sa = std::sin(angle);
  std::array<Eigen::Vector2d, 4> out;
  for (int i = 0; i < 4; ++i)
    out[i] = c + Eigen::Vector2d(ca * local[i].x() - sa * local[i].y(),
                                 sa * local[i].x() + ca * local[i].y());
  return out;
}

cv::Mat DrawTarget(const std::array<Eigen::Vector2d, 4>& corners, double side = 8) {
  cv::Mat image(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int i = 0; i < 4; ++i) PaintSquare(&image, corners[i], side, i == 0 ? kGreen : kRed);
  return image;
}

// Detector settings for drawn targets: every partly covered pixel counts (the coverage is the
// weight).
FiducialDetectorOptions DrawnDetector() {
  FiducialDetectorOptions o;
  o.min_chroma = 1;
  return o;
}

double ShoelaceArea(const std::array<Eigen::Vector2d, 4>& p) {
  double a = 0;
  for (int i = 0; i < 4; ++i) a += p[i].x() * p[(i + 1) % 4].y() - p[(i + 1) % 4].x() * p[i].y();
  return 0.5 * a;
}

// ---------------------------------------------------------------------------------------------------
// DetectColorBlobs

TEST(ColorBlobTest, DrawnSquaresGiveExactSubPixelCentroids) {
  const std::array<Eigen::Vector2d, 4> c = TargetCorners(Eigen::Vector2d(301.37, 222.81), 0.3);
  const cv::Mat image = DrawTarget(c, 9.5);
  FiducialDetections det;
  DetectColorBlobs(image, cv::Rect(), DrawnDetector(), &det);
  ASSERT_EQ(det.green.size(), 1u);
  ASSERT_EQ(det.red.size(), 3u);
  EXPECT_LT((det.green[0].centroid - c[0]).norm(), kDrawnTolPx);
  for (int i = 1; i < 4; ++i) {
    const ColorBlob* b = NearestBlob(det.red, c[i]);
    EXPECT_LT((b->centroid - c[i]).norm(), kDrawnTolPx) << "red " << i;
    // A 9.5 px square over pixel centres covers 10 or 11 columns and rows.
    EXPECT_GE(b->area_px, 100);
    EXPECT_LE(b->area_px, 121);
    EXPECT_TRUE(b->bbox.contains(cv::Point(static_cast<int>(std::lround(c[i].x())),
                                           static_cast<int>(std::lround(c[i].y())))));
  }
  // Weight = sum of chroma = (200 - 30) per fully covered pixel, 9.5^2 pixels' worth (+- rounding).
  EXPECT_NEAR(det.green[0].weight, 170 * 9.5 * 9.5, 0.02 * 170 * 9.5 * 9.5);
}

// The detector against OpenCV's connected components on the per-pixel colour test written out
// plainly.
TEST(ColorBlobTest, MatchesConnectedComponentsWithStatsOnRandomBlobs) {
  std::mt19937 rng(11);
  cv::Mat image(240, 320, CV_8UC3);
  cv::randu(image, cv::Scalar(0, 0, 0), cv::Scalar(90, 90, 90));  // dark, unsaturated clutter
  std::uniform_int_distribution<int> ux(0, 319), uy(0, 239), ur(1, 9), uv(60, 255), uo(0, 60);
  for (int k = 0; k < 60; ++k) {
    const int dominant = uv(rng), other = uo(rng);
    const bool green = k % 2 == 0;
    const int half = other / 2;  // integer on purpose: an 8-bit channel value
    const cv::Scalar color =
        green ? cv::Scalar(other, dominant, half) : cv::Scalar(half, other, dominant);
    if (k % 3 == 0)
      cv::circle(image, cv::Point(ux(rng), uy(rng)), ur(rng), color, cv::FILLED, cv::LINE_8);
    else
      cv::rectangle(image, cv::Rect(ux(rng), uy(rng), ur(rng) * 2, ur(rng)), color, cv::FILLED);
  }
  // Sparse coloured noise pixels: single-pixel components and diagonal touches (8-connectivity).
  for (int k = 0; k < 400; ++k)
    image.at<cv::Vec3b>(uy(rng), ux(rng)) = k % 2 ? cv::Vec3b(10, 180, 10) : cv::Vec3b(10, 10, 180);

  FiducialDetectorOptions options;
  options.min_area_px = 1;
  options.max_candidates = 100000;
  FiducialDetections det;
  DetectColorBlobs(image, cv::Rect(), options, &det);

  for (int color = 0; color < 2; ++color) {
    const int dom = color == 0 ? 1 : 2;  // channel index: G or R
    cv::Mat mask(image.size(), CV_8UC1, cv::Scalar(0));
    cv::Mat weight(image.size(), CV_64FC1, cv::Scalar(0));
    for (int v = 0; v < image.rows; ++v)
      for (int u = 0; u < image.cols; ++u) {
        const cv::Vec3b p = image.at<cv::Vec3b>(v, u);
        const double d = p[dom], o = std::max(p[dom == 1 ? 2 : 1], p[0]);
        if (d - o >= options.min_chroma && d >= options.min_ratio * std::max(o, 1.0)) {
          mask.at<uint8_t>(v, u) = 1;
          weight.at<double>(v, u) = d - o;
        }
      }
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
    std::vector<double> sw(n, 0), su(n, 0), sv(n, 0);
    for (int v = 0; v < image.rows; ++v)
      for (int u = 0; u < image.cols; ++u) {
        const int l = labels.at<int>(v, u);
        const double w = weight.at<double>(v, u);
        sw[l] += w;
        su[l] += w * u;
        sv[l] += w * v;
      }
    const std::vector<ColorBlob>& got = color == 0 ? det.green : det.red;
    ASSERT_EQ(static_cast<int>(got.size()), n - 1) << (color == 0 ? "green" : "red");
    for (int l = 1; l < n; ++l) {
      const Eigen::Vector2d c(su[l] / sw[l], sv[l] / sw[l]);
      const ColorBlob* b = NearestBlob(got, c);
      EXPECT_LT((b->centroid - c).norm(), 1e-9);
      EXPECT_EQ(b->area_px, stats.at<int>(l, cv::CC_STAT_AREA));
      EXPECT_DOUBLE_EQ(b->weight, sw[l]);
      EXPECT_EQ(
          b->bbox,
          cv::Rect(stats.at<int>(l, cv::CC_STAT_LEFT), stats.at<int>(l, cv::CC_STAT_TOP),
                   stats.at<int>(l, cv::CC_STAT_WIDTH), stats.at<int>(l, cv::CC_STAT_HEIGHT)));
    }
    for (size_t i = 1; i < got.size(); ++i) EXPECT_GE(got[i - 1].weight, got[i].weight);
  }
}

// Every (dominant, other) pair of 8-bit values as an isolated pixel, for several option sets: the
// vectorised pre-filter and the threshold table accept exactly the pixels of the per-pixel rule.
TEST(ColorBlobTest, PixelTestIsExactForEveryValuePair) {
  struct Case {
    double chroma, ratio;
  };
  for (const Case& k :
       {Case{25, 1.8}, Case{0, 1.0}, Case{7.5, 3.3}, Case{60, 1.05}, Case{1, 300}}) {
    for (int color = 0; color < 2; ++color) {
      cv::Mat image(512, 512, CV_8UC3, cv::Scalar(0, 0, 0));
      int expected = 0;
      for (int d = 0; d < 256; ++d)
        for (int o = 0; o < 256; ++o) {
          const int other2 = (o * 7) % (o + 1);  // the smaller other channel, varied
          image.at<cv::Vec3b>(2 * d, 2 * o) =
              color == 0 ? cv::Vec3b(o, d, other2) : cv::Vec3b(other2, o, d);
          expected += d > o && d - o >= k.chroma && d >= k.ratio * std::max(o, 1);
        }
      FiducialDetectorOptions options;
      options.min_chroma = k.chroma;
      options.min_ratio = k.ratio;
      options.min_area_px = 1;
      options.max_candidates = 1 << 20;
      FiducialDetections det;
      DetectColorBlobs(image, cv::Rect(), options, &det);
      const std::vector<ColorBlob>& got = color == 0 ? det.green : det.red;
      ASSERT_EQ(static_cast<int>(got.size()), expected)
          << "chroma " << k.chroma << " ratio " << k.ratio;
      for (const ColorBlob& b : got) {
        const int d = static_cast<int>(b.centroid.y()) / 2,
                  o = static_cast<int>(b.centroid.x()) / 2;
        EXPECT_EQ(b.area_px, 1);
        EXPECT_EQ(b.weight, d - o);
        EXPECT_TRUE(d - o >= k.chroma && d >= k.ratio * std::max(o, 1)) << "d " << d << " o " << o;
      }
    }
  }
}

TEST(ColorBlobTest, RoiIsClippedAndAreaAndCandidateLimitsApply) {
  const std::array<Eigen::Vector2d, 4> c = TargetCorners(Eigen::Vector2d(320, 240));
  const cv::Mat image = DrawTarget(c);
  FiducialDetections det;
  // A ROI around the green one only, sticking out of the image: clipped, and the centroid is the
  // same.
  DetectColorBlobs(image, cv::Rect(-100, -100, 400, 340), DrawnDetector(), &det);
  ASSERT_EQ(det.green.size(), 1u);
  EXPECT_EQ(det.red.size(), 0u);
  EXPECT_LT((det.green[0].centroid - c[0]).norm(), kDrawnTolPx);
  // A ROI wholly outside the image finds nothing.
  DetectColorBlobs(image, cv::Rect(700, 10, 50, 50), DrawnDetector(), &det);
  EXPECT_TRUE(det.green.empty() && det.red.empty());
  // Area limits: the 8 px squares have 64..81 pixels.
  FiducialDetectorOptions small = DrawnDetector();
  small.max_area_px = 40;
  DetectColorBlobs(image, cv::Rect(), small, &det);
  EXPECT_TRUE(det.green.empty() && det.red.empty());
  FiducialDetectorOptions big = DrawnDetector();
  big.min_area_px = 100;
  DetectColorBlobs(image, cv::Rect(), big, &det);
  EXPECT_TRUE(det.green.empty() && det.red.empty());
  // Candidate limit: the two heaviest reds are kept, heaviest first.
  cv::Mat uneven = image.clone();
  PaintSquare(&uneven, Eigen::Vector2d(500, 400), 14, kRed);
  FiducialDetectorOptions two = DrawnDetector();
  two.max_candidates = 2;
  DetectColorBlobs(uneven, cv::Rect(), two, &det);
  ASSERT_EQ(det.red.size(), 2u);
  EXPECT_LT((det.red[0].centroid - Eigen::Vector2d(500, 400)).norm(), kDrawnTolPx);
}

TEST(ColorBlobTest, RejectsBadImagesAndOptions) {
  FiducialDetections det;
  EXPECT_THAT(InputErrorMessage([&] { DetectColorBlobs(cv::Mat(), cv::Rect(), {}, &det); }),
              HasSubstr("empty image"));
  const cv::Mat gray(480, 640, CV_8UC1, cv::Scalar(0));
  EXPECT_THAT(InputErrorMessage([&] { DetectColorBlobs(gray, cv::Rect(), {}, &det); }),
              HasSubstr("CV_8UC3"));
  const cv::Mat image(48, 64, CV_8UC3, cv::Scalar(0, 0, 0));
  auto with = [&](auto change) {
    FiducialDetectorOptions o;
    change(o);
    return InputErrorMessage([&] { DetectColorBlobs(image, cv::Rect(), o, &det); });
  };
  EXPECT_THAT(with([](auto& o) { o.min_chroma = -1; }), HasSubstr("min_chroma"));
  EXPECT_THAT(with([](auto& o) { o.min_chroma = NAN; }), HasSubstr("min_chroma"));
  EXPECT_THAT(with([](auto& o) { o.min_ratio = 0.9; }), HasSubstr("min_ratio"));
  EXPECT_THAT(with([](auto& o) { o.min_area_px = 0; }), HasSubstr("min_area_px"));
  EXPECT_THAT(with([](auto& o) { o.max_area_px = 3; }), HasSubstr("max_area_px"));
  EXPECT_THAT(with([](auto& o) { o.max_candidates = 0; }), HasSubstr("max_candidates"));
}

// ---------------------------------------------------------------------------------------------------
// OrderTargetFiducials

FiducialDetections BlobsAt(const std::vector<Eigen::Vector2d>& greens,
                           const std::vector<Eigen::Vector2d>& reds) {
  FiducialDetections d;
  double w = 1000;
  for (const auto& p : greens) d.green.push_back(ColorBlob{p, 50, w -= 10, cv::Rect()});
  for (const auto& p : reds) d.red.push_back(ColorBlob{p, 50, w -= 10, cv::Rect()});
  return d;
}

TEST(FiducialOrderTest, OrdersAnyRotationAndInputOrderWithNegativeArea) {
  for (int deg = 0; deg < 360; deg += 15) {
    const std::array<Eigen::Vector2d, 4> c =
        TargetCorners(Eigen::Vector2d(320, 240), deg * M_PI / 180);
    // Reds given in a scrambled order.
    const FiducialDetections d = BlobsAt({c[0]}, {c[2], c[3], c[1]});
    std::array<Eigen::Vector2d, 4> o;
    std::string why;
    ASSERT_TRUE(OrderTargetFiducials(d, &o, &why)) << deg << " deg: " << why;
    for (int i = 0; i < 4; ++i) EXPECT_EQ(o[i], c[i]) << deg << " deg, fiducial " << i;
    EXPECT_LT(ShoelaceArea(o), 0);
  }
  // A mirrored (seen from behind) target is still ordered with negative area, i.e. not as drawn.
  const std::array<Eigen::Vector2d, 4> c = TargetCorners(Eigen::Vector2d(320, 240));
  std::array<Eigen::Vector2d, 4> o;
  ASSERT_TRUE(OrderTargetFiducials(BlobsAt({c[0]}, {c[3], c[2], c[1]}), &o, nullptr));
  EXPECT_LT(ShoelaceArea(o), 0);
}

TEST(FiducialOrderTest, UsesLargestBlobsAndGivesReasons) {
  const std::array<Eigen::Vector2d, 4> c = TargetCorners(Eigen::Vector2d(320, 240));
  std::array<Eigen::Vector2d, 4> o;
  std::string why;
  // Light extra blobs (weights below the real ones) are ignored.
  FiducialDetections d = BlobsAt({c[0]}, {c[1], c[2], c[3]});
  d.green.push_back(ColorBlob{Eigen::Vector2d(10, 10), 5, 1, cv::Rect()});
  d.red.push_back(ColorBlob{Eigen::Vector2d(600, 20), 5, 1, cv::Rect()});
  ASSERT_TRUE(OrderTargetFiducials(d, &o, &why)) << why;
  for (int i = 0; i < 4; ++i) EXPECT_EQ(o[i], c[i]);

  EXPECT_FALSE(OrderTargetFiducials(BlobsAt({}, {c[1], c[2], c[3]}), &o, &why));
  EXPECT_THAT(why, HasSubstr("no green"));
  EXPECT_FALSE(OrderTargetFiducials(BlobsAt({c[0]}, {c[1], c[2]}), &o, &why));
  EXPECT_THAT(why, HasSubstr("only 2 red"));
  // One red inside the triangle of the others: not convex.
  EXPECT_FALSE(
      OrderTargetFiducials(BlobsAt({c[0]}, {c[1], Eigen::Vector2d(290, 225), c[3]}), &o, &why));
  EXPECT_THAT(why, HasSubstr("convex"));
  // Collinear points: degenerate.
  EXPECT_FALSE(OrderTargetFiducials(
      BlobsAt({Eigen::Vector2d(0, 0)},
              {Eigen::Vector2d(10, 0), Eigen::Vector2d(20, 0), Eigen::Vector2d(30, 0)}),
      &o, &why));
  EXPECT_THAT(why, HasSubstr("convex"));
}

// ---------------------------------------------------------------------------------------------------
// Rendered frames of headcam_docking

// Detected and ordered centroids against the projections of the rendered marker centres, shadows
// off.
TEST(FiducialRenderedTest, CentroidsMatchProjectedMarkerCentresWithoutShadows) {
  Renderer renderer(HeadScene());
  RenderOptions options;
  options.shadows = false;  // sensor blur and noise stay on
  FiducialDetections det;
  int frames_all_clean = 0, markers_checked = 0;
  double worst = 0;
  for (int frame = 0; frame < HeadScene().num_frames; frame += 4) {
    const TruthFrame f = RenderFrame(renderer, frame, options);
    DetectColorBlobs(f.image, cv::Rect(), {}, &det);
    if (f.AllClean()) {
      std::array<Eigen::Vector2d, 4> o;
      std::string why;
      ASSERT_TRUE(OrderTargetFiducials(det, &o, &why)) << "frame " << frame << ": " << why;
      for (int i = 0; i < 4; ++i) {
        const double e = (o[i] - f.truth[i]).norm();
        worst = std::max(worst, e);
        EXPECT_LT(e, kCentroidTolPx)
            << "frame " << frame << " fiducial " << i << " at " << f.truth[i].transpose();
      }
      ++frames_all_clean;
    }
    // Every unoccluded marker, also in frames where another one is covered.
    for (int i = 0; i < 4; ++i) {
      if (!f.clean[i]) continue;
      const ColorBlob* b = NearestBlob(i == 0 ? det.green : det.red, f.truth[i]);
      ASSERT_NE(b, nullptr) << "frame " << frame << " fiducial " << i;
      const double e = (b->centroid - f.truth[i]).norm();
      worst = std::max(worst, e);
      EXPECT_LT(e, kCentroidTolPx) << "frame " << frame << " fiducial " << i;
      ++markers_checked;
    }
  }
  std::printf(
      "[ measured ] shadow-free centroid error: worst %.3f px over %d markers, %d frames with all "
      "four\n",
      worst, markers_checked, frames_all_clean);
  RecordProperty("worst_centroid_error_px", std::to_string(worst));
  EXPECT_GE(frames_all_clean, 25);
  EXPECT_GE(markers_checked, 120);
}

// The realistic case: shadows and sensor noise on, every frame of the sequence; ordering correct
// (index i is marker i) wherever all four are unoccluded.
TEST(FiducialRenderedTest, OrderedCentroidsOverTheSequenceWithShadowsAndNoise) {
  const std::vector<TruthFrame>& seq = Sequence();
  FiducialDetections det;
  std::vector<double> frame_worst;
  int ordered = 0, found_all_partial = 0;
  for (const TruthFrame& f : seq) {
    DetectColorBlobs(f.image, cv::Rect(), {}, &det);
    std::array<Eigen::Vector2d, 4> o;
    std::string why;
    const bool ok = OrderTargetFiducials(det, &o, &why);
    if (!f.AllClean()) {
      found_all_partial += ok;
      continue;
    }
    ASSERT_TRUE(ok) << "frame " << f.frame << ": " << why;
    ++ordered;
    double w = 0;
    for (int i = 0; i < 4; ++i) {
      // Ordering: the i-th ordered point is nearer to marker i than to any other marker.
      for (int j = 0; j < 4; ++j)
        if (j != i) {
          EXPECT_LT((o[i] - f.truth[i]).norm(), (o[i] - f.truth[j]).norm()) << "frame " << f.frame;
        }
      w = std::max(w, (o[i] - f.truth[i]).norm());
    }
    EXPECT_LT(w, kShadowedCentroidTolPx) << "frame " << f.frame;
    frame_worst.push_back(w);
  }
  const double worst = *std::max_element(frame_worst.begin(), frame_worst.end());
  const double median = Percentile(frame_worst, 0.5), p95 = Percentile(frame_worst, 0.95);
  std::printf(
      "[ measured ] shadows+noise: %d frames ordered; per-frame worst error median %.3f, p95 %.3f, "
      "max %.3f px;"
      " %d partly occluded frames also ordered\n",
      ordered, median, p95, worst, found_all_partial);
  RecordProperty("worst_centroid_error_px", std::to_string(worst));
  EXPECT_LT(p95, kShadowedP95TolPx);
  EXPECT_GE(ordered, 120);  // 122 of the 160 frames see all four unoccluded
}

// The independent peers (fiducials_peer.h: cv::inRange on BGR or HSV, cv::findContours,
// cv::moments) on the same frames: wherever all four markers are unoccluded, both sides order four
// fiducials, each ordered point i lies at marker i's truth (both), and ours and the peer's agree.
TEST(FiducialRenderedTest, AgreesWithTheOpenCvPeersAndBothWithTheTruth) {
  const std::vector<TruthFrame>& seq = Sequence();
  FiducialDetections ours, peer;
  OpenCvPeerScratch scratch;
  for (PeerColorSpace space : {PeerColorSpace::kBgr, PeerColorSpace::kHsv}) {
    SCOPED_TRACE(PeerColorSpaceName(space));
    std::vector<double> agree, ours_err, peer_err;
    for (const TruthFrame& f : seq) {
      if (!f.AllClean()) continue;
      DetectColorBlobs(f.image, cv::Rect(), {}, &ours);
      DetectColorBlobsOpenCv(f.image, space, &scratch, &peer);
      std::array<Eigen::Vector2d, 4> po, pp;
      std::string why;
      ASSERT_TRUE(OrderTargetFiducials(ours, &po, &why)) << "frame " << f.frame << ": " << why;
      ASSERT_TRUE(OrderTargetFiducials(peer, &pp, &why))
          << "peer, frame " << f.frame << ": " << why;
      for (int i = 0; i < 4; ++i) {
        agree.push_back((po[i] - pp[i]).norm());
        ours_err.push_back((po[i] - f.truth[i]).norm());
        peer_err.push_back((pp[i] - f.truth[i]).norm());
        EXPECT_LT(ours_err.back(), kShadowedCentroidTolPx) << "frame " << f.frame << " fid " << i;
        EXPECT_LT(peer_err.back(), kPeerShadowedCentroidTolPx)
            << "peer, frame " << f.frame << " fid " << i;
        EXPECT_LT(agree.back(), kPeerAgreementTolPx) << "frame " << f.frame << " fid " << i;
      }
    }
    std::printf(
        "[ measured ] %s peer, %zu markers: ours vs peer median %.3f p95 %.3f max %.3f px; vs "
        "truth ours p95 %.3f max %.3f, peer p95 %.3f max %.3f px\n",
        PeerColorSpaceName(space), agree.size(), Percentile(agree, 0.5), Percentile(agree, 0.95),
        Percentile(agree, 1.0), Percentile(ours_err, 0.95), Percentile(ours_err, 1.0),
        Percentile(peer_err, 0.95), Percentile(peer_err, 1.0));
    EXPECT_GE(agree.size(), 4u * 120);  // 122 of the 160 frames see all four unoccluded
    EXPECT_LT(Percentile(agree, 0.95), kPeerAgreementP95TolPx);
    EXPECT_LT(Percentile(peer_err, 0.95), kShadowedP95TolPx);
  }
}

TEST(FiducialRenderedTest, RobustToBrightnessScaling) {
  Renderer renderer(HeadScene());
  RenderOptions options;
  options.shadows = false;
  FiducialDetections det;
  for (double gain : {0.4, 1.5}) {
    int checked = 0;
    double worst = 0;
    for (int frame = 2; frame < HeadScene().num_frames; frame += 10) {
      const TruthFrame f = RenderFrame(renderer, frame, options);
      if (!f.AllClean()) continue;
      cv::Mat scaled;
      f.image.convertTo(scaled, CV_8UC3, gain);  // saturates
      DetectColorBlobs(scaled, cv::Rect(), {}, &det);
      std::array<Eigen::Vector2d, 4> o;
      std::string why;
      ASSERT_TRUE(OrderTargetFiducials(det, &o, &why))
          << "gain " << gain << " frame " << frame << ": " << why;
      for (int i = 0; i < 4; ++i) {
        const double e = (o[i] - f.truth[i]).norm();
        worst = std::max(worst, e);
        EXPECT_LT(e, kLightingTolPx) << "gain " << gain << " frame " << frame << " fiducial " << i;
      }
      ++checked;
    }
    std::printf("[ measured ] brightness x%.1f: worst %.3f px over %d frames\n", gain, worst,
                checked);
    EXPECT_GE(checked, 8);
  }
}

// A copy of the scene without the target and its markers: the room, table, robot link and hand
// only.
Scene SceneWithoutTarget() {
  Scene s = HeadScene();
  s.objects.erase(
      std::remove_if(s.objects.begin(), s.objects.end(),
                     [](const SceneObject& o) { return o.is_marker || o.id == kTargetId; }),
      s.objects.end());
  s.markers.clear();
  return s;
}

TEST(FiducialRenderedTest, NoTargetMeansNoDetectionAndTheTrackerStaysLost) {
  std::vector<cv::Mat> images;
  images.emplace_back(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  // Random grey texture with mild colour (no channel dominates by the ratio 1.8), fixed seed.
  {
    cv::Mat lum(30, 40, CV_8UC1), tint(30, 40, CV_8UC3), small, big;
    cv::RNG rng(5);
    rng.fill(lum, cv::RNG::UNIFORM, 40, 230);
    rng.fill(tint, cv::RNG::UNIFORM, cv::Scalar(0, 0, 0), cv::Scalar(20, 20, 20));
    cv::cvtColor(lum, small, cv::COLOR_GRAY2BGR);
    small += tint;
    cv::resize(small, big, cv::Size(640, 480), 0, 0, cv::INTER_CUBIC);
    cv::Mat noise(480, 640, CV_8UC3);
    rng.fill(noise, cv::RNG::NORMAL, cv::Scalar(0, 0, 0), cv::Scalar(4, 4, 4));
    images.push_back(big + noise);
  }
  // Rendered head-camera views of the scene without the target.
  const Scene empty = SceneWithoutTarget();
  Renderer renderer(empty);
  for (int frame : {10, 60, 95}) {
    renderer.SetTime(empty.TimeOfFrame(frame));
    RenderOutput out;
    renderer.RenderCamera("hmd", frame, RenderOptions{}, &out);
    images.push_back(out.image);
  }
  FiducialDetections det;
  for (size_t k = 0; k < images.size(); ++k) {
    DetectColorBlobs(images[k], cv::Rect(), {}, &det);
    EXPECT_TRUE(det.green.empty()) << "image " << k;
    EXPECT_TRUE(det.red.empty()) << "image " << k;
  }
  FiducialTracker tracker;
  TrackerOutput out;
  for (int rep = 0; rep < 2; ++rep)
    for (const cv::Mat& image : images) {
      tracker.Process(image, &out);
      EXPECT_EQ(out.state, TargetState::kLost);
      EXPECT_TRUE(out.full_search);
    }
  EXPECT_EQ(tracker.stats().lost, tracker.stats().frames);
  EXPECT_EQ(tracker.stats().full_searches, tracker.stats().frames);
}

// ---------------------------------------------------------------------------------------------------
// FiducialTracker

TEST(TrackerTest, TracksTheWholeRenderedSequence) {
  const std::vector<TruthFrame>& seq = Sequence();
  TrackerOptions raw_options;
  raw_options.output_filtered = false;
  FiducialTracker filtered, raw(raw_options);
  TrackerOutput fo, ro;
  std::vector<double> filtered_err, raw_err;
  int not_lost = 0;
  for (const TruthFrame& f : seq) {
    filtered.Process(f.image, &fo);
    raw.Process(f.image, &ro);
    not_lost += fo.state != TargetState::kLost;
    EXPECT_EQ(fo.state, ro.state) << "frame "
                                  << f.frame;  // the output mode does not change the tracking
    if (!f.AllClean() || fo.state == TargetState::kLost) continue;
    for (int i = 0; i < 4; ++i) {
      filtered_err.push_back((fo.points[i] - f.truth[i]).norm());
      raw_err.push_back((ro.points[i] - f.truth[i]).norm());
    }
  }
  const TrackerStats& s = filtered.stats();
  const double pct = 100.0 * not_lost / static_cast<double>(seq.size());
  std::printf(
      "[ measured ] %d frames: %.1f %% not lost (tracked %lld, predicted %lld, acquired %lld, lost "
      "%lld, "
      "full searches %lld)\n",
      static_cast<int>(seq.size()), pct, static_cast<long long>(s.tracked),
      static_cast<long long>(s.predicted), static_cast<long long>(s.acquired),
      static_cast<long long>(s.lost), static_cast<long long>(s.full_searches));
  std::printf(
      "[ measured ] error where all four unoccluded: raw median %.3f p95 %.3f max %.3f px; "
      "filtered median %.3f "
      "p95 %.3f max %.3f px\n",
      Percentile(raw_err, 0.5), Percentile(raw_err, 0.95), Percentile(raw_err, 1.0),
      Percentile(filtered_err, 0.5), Percentile(filtered_err, 0.95), Percentile(filtered_err, 1.0));
  RecordProperty("tracked_percent", std::to_string(pct));
  EXPECT_EQ(s.frames, static_cast<int64_t>(seq.size()));
  EXPECT_EQ(s.tracked + s.predicted + s.acquired + s.lost, s.frames);
  // The hand only ever covers part of fiducial 1 (at least 21 of its pixels stay visible), so the
  // target is never lost: acquired once on frame 0, then tracked.
  EXPECT_EQ(not_lost, static_cast<int>(seq.size()));
  EXPECT_EQ(s.acquired, 1);
  // Raw measurements: the detector's accuracy (shadow-biased frames make the tail; see above).
  EXPECT_LT(Percentile(raw_err, 0.95), kShadowedP95TolPx);
  EXPECT_LT(Percentile(raw_err, 1.0), kShadowedCentroidTolPx);
  // Filtered positions lag the fast head motion: with alpha 0.85, beta 0.4 the steady-state lag is
  // (1 - alpha) / beta = 0.375 times the image acceleration, which reaches 19 px/frame^2 here.
  // Measured median 1.8, p95 3.7, max 5.7 px; the bounds add 25 to 40 %.
  EXPECT_LT(Percentile(filtered_err, 0.5), 2.5);
  EXPECT_LT(Percentile(filtered_err, 0.95), 5.0);
  EXPECT_LT(Percentile(filtered_err, 1.0), 7.0);
}

// Paints over marker `id` (its mask pixels grown by 2 px, for the anti-aliased edge) with the
// target's black.
cv::Mat HideMarker(const TruthFrame& f, int id) {
  cv::Mat region = f.mask == id, grown;
  cv::dilate(region, grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
  cv::Mat image = f.image.clone();
  image.setTo(cv::Scalar(8, 8, 8), grown);
  return image;
}

// Frames 10..29 see all four fiducials unoccluded; fiducial 2 (id 22) is hidden on frames
// [15, 15 + hidden).
std::vector<TargetState> RunOcclusion(int hidden, std::vector<TrackerOutput>* outputs,
                                      const TrackerOptions& options = {}) {
  const std::vector<TruthFrame>& seq = Sequence();
  FiducialTracker tracker(options);
  std::vector<TargetState> states;
  for (int frame = 10; frame < 30; ++frame) {
    const TruthFrame& f = seq[frame];
    EXPECT_TRUE(f.AllClean()) << "frame " << frame;
    const bool hide = frame >= 15 && frame < 15 + hidden;
    TrackerOutput out;
    tracker.Process(hide ? HideMarker(f, HeadScene().markers[2].object_id) : f.image, &out);
    states.push_back(out.state);
    outputs->push_back(out);
  }
  return states;
}

TEST(TrackerTest, PredictsAFiducialHiddenForTwoFramesAndKeepsTracking) {
  std::vector<TrackerOutput> out;
  const std::vector<TargetState> s = RunOcclusion(2, &out);
  using TS = TargetState;
  std::vector<TS> expected = {TS::kAcquired};
  for (int frame = 11; frame < 30; ++frame)
    expected.push_back(frame == 15 || frame == 16 ? TS::kPredicting : TS::kTracking);
  EXPECT_EQ(s, expected);
  EXPECT_EQ(out[5].fiducials[2].frames_unseen, 1);
  EXPECT_EQ(out[6].fiducials[2].frames_unseen, 2);
  EXPECT_FALSE(out[6].fiducials[2].measured);
  EXPECT_TRUE(out[6].fiducials[1].measured);
  EXPECT_EQ(out[7].fiducials[2].frames_unseen, 0);
  // The hidden fiducial is carried along by the motion of the three measured ones (filtered, so it
  // lags like them): measured 2.6 and 3.9 px from the truth.
  const std::vector<TruthFrame>& seq = Sequence();
  for (int k : {5, 6}) {
    const double e = (out[k].points[2] - seq[10 + k].truth[2]).norm();
    std::printf("[ measured ] frame %d: hidden fiducial predicted %.2f px from the truth\n", 10 + k,
                e);
    EXPECT_LT(e, 5.0);
  }
}

TEST(TrackerTest, LosesAFiducialHiddenForFiveFramesAndReacquires) {
  std::vector<TrackerOutput> out;
  const std::vector<TargetState> s = RunOcclusion(5, &out);
  using TS = TargetState;
  std::vector<TS> expected = {TS::kAcquired};
  for (int frame = 11; frame < 30; ++frame) {
    if (frame >= 15 && frame <= 17)
      expected.push_back(TS::kPredicting);  // predicted for max_predicted_frames = 3 frames
    else if (frame == 18 || frame == 19)
      expected.push_back(
          TS::kLost);  // 18: the 4th unseen frame; 19: a whole-image search finds 2 reds
    else if (frame == 20)
      expected.push_back(TS::kAcquired);  // visible again: found by the whole-image search
    else
      expected.push_back(TS::kTracking);
  }
  EXPECT_EQ(s, expected);
  EXPECT_FALSE(out[8].full_search);  // the frame it is declared lost still searched windows
  EXPECT_TRUE(out[9].full_search);
  EXPECT_TRUE(out[10].full_search);
  EXPECT_FALSE(out[11].full_search);
  // Reacquired positions are the raw measurements of frame 20.
  const std::vector<TruthFrame>& seq = Sequence();
  for (int i = 0; i < 4; ++i)
    EXPECT_LT((out[10].points[i] - seq[20].truth[i]).norm(), kShadowedP95TolPx);
}

// Without the motion of the measured fiducials, the constant-velocity prediction of the hidden one
// falls behind the fast head motion (the image velocity turns from +13 to -16 px/frame within five
// frames here): 30 px off after two hidden frames and ~47 px on the third, outside its window, so
// the fiducial is not found again when it reappears and the target is lost.
TEST(TrackerTest, ConstantVelocityAlonePredictsPoorlyUnderFastHeadMotion) {
  TrackerOptions options;
  options.predict_unseen_from_measured = false;
  std::vector<TrackerOutput> out;
  const std::vector<TargetState> s = RunOcclusion(2, &out, options);
  using TS = TargetState;
  EXPECT_EQ(s[5], TS::kPredicting);
  EXPECT_EQ(s[6], TS::kPredicting);
  EXPECT_EQ(s[7], TS::kPredicting);  // visible again, but not in its window
  EXPECT_EQ(s[8], TS::kLost);
  EXPECT_EQ(s[9], TS::kAcquired);
  const double e = (out[6].points[2] - Sequence()[16].truth[2]).norm();
  std::printf(
      "[ measured ] constant velocity only: hidden fiducial %.1f px from the truth after 2 "
      "frames\n",
      e);
  EXPECT_GT(e, 15.0);
}

TEST(TrackerTest, ConstantVelocityConvergesWithZeroSteadyStateError) {
  const Eigen::Vector2d start(150, 330), velocity(2.3, -1.7);  // px per frame
  TrackerOptions options;
  options.detector = DrawnDetector();
  FiducialTracker tracker(options);
  TrackerOutput out;
  std::array<Eigen::Vector2d, 4> ref_x,
      ref_v;  // a plain alpha-beta filter on the tracker's measurements
  for (int k = 0; k < 80; ++k) {
    const std::array<Eigen::Vector2d, 4> c = TargetCorners(start + k * velocity, 0.2);
    tracker.Process(DrawTarget(c), &out);
    ASSERT_EQ(out.state, k == 0 ? TargetState::kAcquired : TargetState::kTracking) << "frame " << k;
    for (int i = 0; i < 4; ++i) {
      const FiducialTrack& f = out.fiducials[i];
      if (k == 0) {
        ref_x[i] = f.measurement;
        ref_v[i].setZero();
      } else {
        const Eigen::Vector2d xp = ref_x[i] + ref_v[i];
        const Eigen::Vector2d r = f.measurement - xp;
        ref_x[i] = xp + options.alpha * r;
        ref_v[i] += options.beta * r;
      }
      // Known answer: the filter equations, to rounding.
      EXPECT_LT((f.position - ref_x[i]).norm(), 1e-9) << "frame " << k;
      EXPECT_LT((f.velocity - ref_v[i]).norm(), 1e-9) << "frame " << k;
      EXPECT_LT((f.measurement - c[i]).norm(), kDrawnTolPx) << "frame " << k;
      if (k >= 40) {
        // Converged: the alpha-beta filter has no steady-state error for constant velocity (the
        // transient decays by ~0.6 per frame with these gains; 40 frames take it far below the
        // noise).
        EXPECT_LT((f.velocity - velocity).norm(), kDrawnTolPx) << "frame " << k;
        EXPECT_LT((f.position - c[i]).norm(), kDrawnTolPx) << "frame " << k;
        EXPECT_LT((out.points[i] - c[i]).norm(), kDrawnTolPx) << "frame " << k;
      }
    }
    if (k == 1) {
      EXPECT_GT((out.fiducials[0].velocity - velocity).norm(), 0.5);  // started from rest
    }
  }
}

TEST(TrackerTest, FilterSmoothsANoisyCircle) {
  // The target's centre moves on a circle (radius 50 px, 90 frames per turn); each frame it is
  // drawn at the true position plus Gaussian noise (sigma 1 px, fixed seed), as in the paper's
  // Fig. 6.
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 1.0);
  TrackerOptions options;
  options.detector = DrawnDetector();
  TrackerOptions raw_options = options;
  raw_options.output_filtered = false;
  FiducialTracker filtered(options), raw(raw_options);
  TrackerOutput fo, ro;
  double sse_filtered = 0, sse_raw = 0;
  int n = 0;
  for (int k = 0; k < 300; ++k) {
    const double a = 2 * M_PI * k / 90.0;
    const Eigen::Vector2d truth(320 + 50 * std::cos(a), 240 + 50 * std::sin(a));
    const Eigen::Vector2d noisy = truth + Eigen::Vector2d(noise(rng), noise(rng));
    const std::array<Eigen::Vector2d, 4> c = TargetCorners(noisy), t = TargetCorners(truth);
    const cv::Mat image = DrawTarget(c);
    filtered.Process(image, &fo);
    raw.Process(image, &ro);
    ASSERT_NE(fo.state, TargetState::kLost) << "frame " << k;
    if (k < 20) continue;  // start-up transient
    for (int i = 0; i < 4; ++i) {
      sse_filtered += (fo.points[i] - t[i]).squaredNorm();
      sse_raw += (ro.points[i] - t[i]).squaredNorm();
      ++n;
    }
  }
  const double rms_filtered = std::sqrt(sse_filtered / n), rms_raw = std::sqrt(sse_raw / n);
  std::printf("[ measured ] noisy circle: raw RMS %.3f px, filtered RMS %.3f px\n", rms_raw,
              rms_filtered);
  // Theory for alpha 0.85, beta 0.4: the noise is reduced to sqrt(0.76) = 0.87 of the raw, plus a
  // lag of 0.375 * 50 * (2 pi / 90)^2 = 0.09 px on the circle.
  EXPECT_LT(rms_filtered, rms_raw);
  EXPECT_LT(rms_filtered, 0.93 * rms_raw);
}

TEST(TrackerTest, RejectsBadOptionsNamingTheField) {
  auto with = [](auto change) {
    TrackerOptions o;
    change(o);
    return InputErrorMessage([&] { FiducialTracker t(o); });
  };
  EXPECT_THAT(with([](auto& o) { o.alpha = 0; }), HasSubstr("alpha"));
  EXPECT_THAT(with([](auto& o) { o.alpha = 1.01; }), HasSubstr("alpha"));
  EXPECT_THAT(with([](auto& o) { o.alpha = NAN; }), HasSubstr("alpha"));
  EXPECT_THAT(with([](auto& o) { o.beta = -0.1; }), HasSubstr("beta"));
  EXPECT_THAT(with([](auto& o) { o.beta = 2; }), HasSubstr("beta"));
  EXPECT_THAT(with([](auto& o) { o.max_predicted_frames = -1; }),
              HasSubstr("max_predicted_frames"));
  EXPECT_THAT(with([](auto& o) { o.min_window_px = 0; }), HasSubstr("min_window_px"));
  EXPECT_THAT(with([](auto& o) { o.min_window_px = INFINITY; }), HasSubstr("min_window_px"));
  EXPECT_THAT(with([](auto& o) { o.window_velocity_factor = -1; }),
              HasSubstr("window_velocity_factor"));
  EXPECT_THAT(with([](auto& o) { o.detector.min_ratio = 0.5; }), HasSubstr("min_ratio"));
  EXPECT_THAT(with([](auto& o) { o.detector.max_candidates = 2; }), HasSubstr("max_candidates"));
  EXPECT_EQ(with([](auto& o) {
              o.alpha = 1;
              o.beta = 0;
            }),
            "<no tp::InputError thrown>");
}

TEST(TrackerTest, RejectsBadImagesAndResets) {
  FiducialTracker tracker;
  TrackerOutput out;
  EXPECT_THAT(InputErrorMessage([&] { tracker.Process(cv::Mat(), &out); }),
              HasSubstr("empty image"));
  const cv::Mat gray(480, 640, CV_8UC1, cv::Scalar(0));
  EXPECT_THAT(InputErrorMessage([&] { tracker.Process(gray, &out); }), HasSubstr("CV_8UC3"));
  EXPECT_EQ(tracker.stats().frames, 0);

  tracker.Process(DrawTarget(TargetCorners(Eigen::Vector2d(320, 240))), &out);
  EXPECT_EQ(out.state, TargetState::kAcquired);
  EXPECT_EQ(out.frame, 0);
  tracker.Process(DrawTarget(TargetCorners(Eigen::Vector2d(321, 240))), &out);
  EXPECT_EQ(out.state, TargetState::kTracking);
  EXPECT_EQ(out.frame, 1);
  tracker.Reset();
  EXPECT_EQ(tracker.stats().frames, 0);
  tracker.Process(DrawTarget(TargetCorners(Eigen::Vector2d(321, 240))), &out);
  EXPECT_EQ(out.state, TargetState::kAcquired);
  EXPECT_EQ(out.frame, 0);
  EXPECT_STREQ(TargetStateName(TargetState::kPredicting), "predicting");
}

// A target that jumps farther than the search windows between frames is lost after the prediction
// frames and found again by the whole-image search.
TEST(TrackerTest, ReacquiresAfterAJump) {
  FiducialTracker tracker;
  TrackerOutput out;
  std::vector<TargetState> states;
  for (int k = 0; k < 10; ++k) {
    const Eigen::Vector2d c = k < 3 ? Eigen::Vector2d(200, 200) : Eigen::Vector2d(420, 300);
    tracker.Process(DrawTarget(TargetCorners(c)), &out);
    states.push_back(out.state);
  }
  using TS = TargetState;
  EXPECT_EQ(states, (std::vector<TS>{TS::kAcquired, TS::kTracking, TS::kTracking, TS::kPredicting,
                                     TS::kPredicting, TS::kPredicting, TS::kLost, TS::kAcquired,
                                     TS::kTracking, TS::kTracking}));
  EXPECT_LT((out.points[0] - TargetCorners(Eigen::Vector2d(420, 300))[0]).norm(), 0.1);
}

TEST(OptionsCheckTest, FiducialOptionsNameTheField) {
  EXPECT_NO_THROW(FiducialDetectorOptions().Check());
  EXPECT_NO_THROW(TrackerOptions().Check());
  FiducialDetectorOptions d;
  d.max_area_px = 2;
  EXPECT_THAT(InputErrorMessage([&] { d.Check(); }),
              HasSubstr("FiducialDetectorOptions.max_area_px = 2: must be >= min_area_px = 4"));
  d = {};
  d.min_ratio = NAN;
  EXPECT_THAT(InputErrorMessage([&] { d.Check(); }),
              HasSubstr("FiducialDetectorOptions.min_ratio"));
  TrackerOptions t;
  t.detector.max_candidates = 2;
  EXPECT_THAT(InputErrorMessage([&] { t.Check(); }),
              HasSubstr("TrackerOptions.detector.max_candidates = 2"));
  t = {};
  t.beta = NAN;
  EXPECT_THAT(InputErrorMessage([&] { t.Check(); }), HasSubstr("TrackerOptions.beta"));
  t = {};
  t.detector.min_area_px = 0;
  EXPECT_THAT(InputErrorMessage([&] { t.Check(); }),
              HasSubstr("FiducialDetectorOptions.min_area_px = 0"));
}

}  // namespace
}  // namespace tp::station
