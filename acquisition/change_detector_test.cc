#include "acquisition/change_detector.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/malloc_counter.h"
#include "datasets/synthetic/renderer.h"
#include "datasets/synthetic/scene.h"

namespace {
using tp::testing::g_allocations;
using tp::testing::g_count_allocations;
}  // namespace

namespace tp::acq {
namespace {

using ::testing::HasSubstr;

constexpr int kW = 320, kH = 240;
// The docking scene's sensor model (datasets/synthetic/scenes/docking_remote.yaml `noise`).
constexpr double kNoiseSigma = 1.5;
constexpr double kBlurSigma = 0.5;

// A textured static background in grey levels 20..120 per channel (well away from the objects'
// colour below, so the ground-truth change set is exact), blurred like the renderer's sensor.
cv::Mat MakeBackground(uint32_t seed) {
  cv::Mat img(kH, kW, CV_8UC3);
  cv::RNG rng(seed);
  cv::Mat small(kH / 4, kW / 4, CV_8UC3);
  rng.fill(small, cv::RNG::UNIFORM, cv::Scalar::all(20), cv::Scalar::all(121));
  cv::resize(small, img, img.size(), 0, 0, cv::INTER_LINEAR);
  cv::GaussianBlur(img, img, cv::Size(0, 0), kBlurSigma);
  return img;
}

// Adds the sensor noise (sigma kNoiseSigma, fixed seed) and quantises.
cv::Mat AddNoise(const cv::Mat& clean, uint64_t seed) {
  cv::Mat f;
  clean.convertTo(f, CV_32FC3);
  cv::Mat n(clean.size(), CV_32FC3);
  cv::RNG rng(seed);
  rng.fill(n, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(kNoiseSigma));
  f += n;
  cv::Mat out;
  f.convertTo(out, CV_8UC3);  // saturating, rounding
  return out;
}

const cv::Scalar kObjectColour(220, 200, 230);

void DrawObject(cv::Mat* img, const cv::Rect& r) { (*img)(r).setTo(kObjectColour); }

ChangeDetector LearnedDetector(const cv::Mat& background, ChangeDetectorOptions opt = {}) {
  ChangeDetector det("cam0", kW, kH, opt);
  for (int i = 0; i < opt.learn_frames; ++i) det.LearnBackground(AddNoise(background, 1000 + i));
  EXPECT_TRUE(det.ready());
  return det;
}

int Count(const cv::Mat& m) { return cv::countNonZero(m); }

// Pixels of `a` not in `b`.
int CountOutside(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::bitwise_and(a, ~b, d);
  return cv::countNonZero(d);
}

cv::Mat Dilated(const cv::Mat& m, int r) {
  cv::Mat out, tmp;
  DilateSquare(m, r, &out, &tmp);
  return out;
}

// ------------------------------------------------------------------------------------------------

TEST(ChangeDetectorTest, StaticNoisyFramesEmitNothing) {
  const cv::Mat bg = MakeBackground(1);
  ChangeDetector det = LearnedDetector(bg);
  ChangeResult res;
  int raw_total = 0;
  for (int i = 0; i < 30; ++i) {
    det.Detect(AddNoise(bg, 5000 + i), &res);
    EXPECT_EQ(res.changed_pixels, 0) << "frame " << i;
    EXPECT_EQ(res.dilated_pixels, 0) << "frame " << i;
    EXPECT_TRUE(res.regions.empty()) << "frame " << i;
    EXPECT_NEAR(res.gain, 1.0, 0.01);
    raw_total += res.raw_pixels;
  }
  // max(4 sigma, 8 grey levels) on N(0, 1.5^2 (1 + 1/5)) noise: a handful of raw speckles at most.
  EXPECT_LT(raw_total, 30 * kW * kH / 1000);
}

TEST(ChangeDetectorTest, SingleBackgroundImageGiven) {
  const cv::Mat bg = MakeBackground(2);
  ChangeDetector det("cam3", kW, kH);
  EXPECT_FALSE(det.ready());
  det.SetBackground({AddNoise(bg, 77)});
  EXPECT_TRUE(det.ready());
  ChangeResult res;
  for (int i = 0; i < 10; ++i) {
    det.Detect(AddNoise(bg, 900 + i), &res);
    EXPECT_TRUE(res.regions.empty()) << "frame " << i;
  }
  cv::Mat moved = bg.clone();
  DrawObject(&moved, cv::Rect(100, 80, 40, 30));
  det.Detect(AddNoise(moved, 5), &res);
  ASSERT_EQ(res.regions.size(), 1u);
  EXPECT_EQ(res.regions[0].changed_area, 40 * 30);
}

// An object present in the background moves by a known offset: the change is exactly the
// symmetric difference of its old and new footprints (uniform colour, so the overlap is unchanged).
TEST(ChangeDetectorTest, MovedObjectChangesOnlyWhereItMoved) {
  const cv::Rect at(60, 50, 70, 50);
  const cv::Point offset(45, 25);
  const cv::Rect moved_to = at + offset;
  cv::Mat bg = MakeBackground(3);
  DrawObject(&bg, at);
  cv::Mat frame = MakeBackground(3);
  DrawObject(&frame, moved_to);

  cv::Mat a = cv::Mat::zeros(kH, kW, CV_8UC1), b = a.clone();
  a(at).setTo(255);
  b(moved_to).setTo(255);
  cv::Mat gt;
  cv::bitwise_xor(a, b, gt);

  ChangeDetectorOptions opt;
  ChangeDetector det = LearnedDetector(bg, opt);
  ChangeResult res;
  det.Detect(AddNoise(frame, 42), &res);

  // The closing may fill concave corners of the L-shaped change sets by up to close_radius pixels;
  // nothing else may be reported outside the ground truth.
  const int kShapeTolPx = opt.close_radius;
  EXPECT_EQ(CountOutside(res.mask, Dilated(gt, kShapeTolPx)), 0);
  EXPECT_EQ(CountOutside(gt, res.mask), 0);  // every moved pixel found (contrast >= 80 grey levels)
  // The dilated mask covers the ground truth dilated by the margin, and no more than that plus the
  // shape tolerance.
  EXPECT_EQ(CountOutside(Dilated(gt, opt.dilate_margin), res.dilated), 0);
  EXPECT_EQ(CountOutside(res.dilated, Dilated(gt, opt.dilate_margin + kShapeTolPx)), 0);
  // The two L-shaped parts are joined by the dilation (they touch): one region covering both boxes.
  ASSERT_EQ(res.regions.size(), 1u);
  const cv::Rect all = (at | moved_to);
  EXPECT_EQ(res.regions[0].box, (all + cv::Point(-opt.dilate_margin, -opt.dilate_margin)) +
                                    cv::Size(2 * opt.dilate_margin, 2 * opt.dilate_margin));
  EXPECT_EQ(res.regions[0].label, 1);
  EXPECT_EQ(res.regions[0].area, Count(res.dilated));
  EXPECT_EQ(res.regions[0].changed_area, Count(res.mask));
  // Labels are exactly the dilated mask.
  cv::Mat labelled = res.labels > 0;
  EXPECT_EQ(CountOutside(labelled, res.dilated) + CountOutside(res.dilated, labelled), 0);
}

TEST(ChangeDetectorTest, SmallAndSeparateRegions) {
  const cv::Mat bg = MakeBackground(4);
  ChangeDetectorOptions opt;
  opt.min_region_area = 60;
  ChangeDetector det = LearnedDetector(bg, opt);
  cv::Mat frame = bg.clone();
  DrawObject(&frame, cv::Rect(20, 20, 30, 30));    // region A
  DrawObject(&frame, cv::Rect(200, 150, 40, 20));  // region B
  DrawObject(&frame, cv::Rect(150, 30, 6, 6));     // 36 px < min area: dropped
  ChangeResult res;
  det.Detect(AddNoise(frame, 8), &res);
  ASSERT_EQ(res.regions.size(), 2u);
  EXPECT_EQ(res.regions[0].changed_area, 900);
  EXPECT_EQ(res.regions[1].changed_area, 800);
  EXPECT_EQ(res.regions[0].box, cv::Rect(20 - 8, 20 - 8, 46, 46));
  EXPECT_EQ(res.regions[1].box, cv::Rect(200 - 8, 150 - 8, 56, 36));
  EXPECT_EQ(res.changed_pixels, 1700);
}

// A global 20 % brightening (exposure or light change) is absorbed by the gain term and reported
// as change without it.
TEST(ChangeDetectorTest, GlobalGainChange) {
  const cv::Mat bg = MakeBackground(5);
  cv::Mat brighter;
  bg.convertTo(brighter, CV_8UC3, 1.2);
  ChangeResult res;
  {
    ChangeDetector det = LearnedDetector(bg);
    det.Detect(AddNoise(brighter, 3), &res);
    EXPECT_NEAR(res.gain, 1.2, 0.02);
    EXPECT_TRUE(res.regions.empty());
    cv::Mat with_object = brighter.clone();
    DrawObject(&with_object, cv::Rect(100, 100, 50, 40));
    det.Detect(AddNoise(with_object, 4), &res);
    EXPECT_NEAR(res.gain, 1.2, 0.02);
    ASSERT_EQ(res.regions.size(), 1u);
    EXPECT_EQ(res.regions[0].changed_area, 2000);
  }
  {
    ChangeDetectorOptions opt;
    opt.normalise_gain = false;
    ChangeDetector det = LearnedDetector(bg, opt);
    det.Detect(AddNoise(brighter, 3), &res);
    EXPECT_EQ(res.gain, 1.0);
    EXPECT_GT(res.changed_pixels, kW * kH / 4);
  }
}

TEST(ChangeDetectorTest, BadInputNamesTheCamera) {
  ChangeDetector det("cam5", kW, kH);
  ChangeResult res;
  const cv::Mat bg = MakeBackground(6);
  try {
    det.Detect(bg, &res);
    FAIL() << "Detect before learning must throw";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("camera 'cam5'"));
    EXPECT_THAT(e.what(), HasSubstr("before the background is known"));
  }
  det.LearnBackground(bg);
  EXPECT_FALSE(det.ready());  // 1 of 10
  EXPECT_THROW(det.Detect(bg, &res), InputError);

  const cv::Mat wrong_size(kH + 1, kW, CV_8UC3, cv::Scalar::all(0));
  const cv::Mat wrong_type(kH, kW, CV_8UC1, cv::Scalar::all(0));
  try {
    det.LearnBackground(wrong_size);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("camera 'cam5'"));
    EXPECT_THAT(e.what(), HasSubstr("expected a 320x240 CV_8UC3"));
    EXPECT_THAT(e.what(), HasSubstr("got 320x241"));
  }
  try {
    det.SetBackground({bg, wrong_type});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("camera 'cam5'"));
    EXPECT_THAT(e.what(), HasSubstr("background frame 1"));
  }
  EXPECT_THROW(det.SetBackground({}), InputError);
  det.SetBackground({bg});
  try {
    det.Detect(wrong_type, &res);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("camera 'cam5'"));
    EXPECT_THAT(e.what(), HasSubstr("Detect"));
  }
  EXPECT_THROW(det.Detect(cv::Mat(), &res), InputError);

  ChangeDetectorOptions bad;
  bad.k_sigma = -1;
  try {
    ChangeDetector d("cam0", kW, kH, bad);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("k_sigma"));
  }
  EXPECT_THROW(ChangeDetector("cam0", 0, kH), InputError);
  EXPECT_THROW(ChangeDetector("", kW, kH), InputError);
}

// After the first frame, Detect and the tracker make no heap allocation at all (malloc family,
// so operator new and cv::Mat buffers included) and keep every cv::Mat buffer.
TEST(ChangeDetectorTest, AllocationCounterSeesOpenCvAndNew) {
  g_allocations = 0;
  g_count_allocations = true;
  {
    cv::Mat m(10, 10, CV_8UC1);
    std::vector<int> v(10);
    auto p = std::make_unique<int>(3);
  }
  g_count_allocations = false;
  EXPECT_GE(g_allocations.load(), 3);
}

TEST(ChangeDetectorTest, NoAllocationAfterFirstFrame) {
  const cv::Mat bg = MakeBackground(7);
  ChangeDetectorOptions opt;
  opt.suppress_shadows = true;  // every branch of the per-pixel test
  ChangeDetector det = LearnedDetector(bg, opt);
  RegionTracker tracker;
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 8; ++i) {
    cv::Mat f = bg.clone();
    DrawObject(&f, cv::Rect(10 + 20 * i, 40, 30, 30));
    if (i % 2 == 0) DrawObject(&f, cv::Rect(200, 150 - 5 * i, 20, 50));
    frames.push_back(AddNoise(f, 300 + i));
  }
  ChangeResult res;
  std::vector<uint32_t> removed;
  removed.reserve(64);
  det.Detect(frames[0], &res);
  tracker.Update(&res.regions, &removed);
  const uint8_t* raw = res.raw.data;
  const uint8_t* mask = res.mask.data;
  const uint8_t* dil = res.dilated.data;
  const uint8_t* lab = res.labels.data;
  // The detector alone: nothing from the second frame on.
  g_allocations = 0;
  g_count_allocations = true;
  for (const cv::Mat& f : frames) det.Detect(f, &res);
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0) << "Detect allocated";
  g_allocations = 0;
  g_count_allocations = true;
  int regions_seen = 0;
  for (int rep = 0; rep < 3; ++rep) {
    for (const cv::Mat& f : frames) {
      det.Detect(f, &res);
      tracker.Update(&res.regions, &removed);
      regions_seen += static_cast<int>(res.regions.size());
    }
  }
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_GT(regions_seen, 0);
  EXPECT_EQ(res.raw.data, raw);
  EXPECT_EQ(res.mask.data, mask);
  EXPECT_EQ(res.dilated.data, dil);
  EXPECT_EQ(res.labels.data, lab);
}

// ------------------------------------------------------------------------------------------------
// Morphology and remap helpers.

TEST(MorphologyTest, SquareKnownAnswers) {
  cv::Mat m = cv::Mat::zeros(20, 30, CV_8UC1), out, tmp;
  m.at<uint8_t>(10, 15) = 1;
  DilateSquare(m, 2, &out, &tmp);
  EXPECT_EQ(Count(out), 25);
  EXPECT_EQ(Count(out(cv::Rect(13, 8, 5, 5))), 25);
  EXPECT_EQ(out.at<uint8_t>(10, 15), 255);
  cv::Mat back;
  ErodeSquare(out, 2, &back, &tmp);
  EXPECT_EQ(Count(back), 1);
  EXPECT_EQ(back.at<uint8_t>(10, 15), 255);
  // Border: a block touching the left edge is not eroded from that side (outside counts as set).
  cv::Mat edge = cv::Mat::zeros(20, 30, CV_8UC1);
  edge(cv::Rect(0, 5, 6, 10)).setTo(255);
  ErodeSquare(edge, 1, &out, &tmp);
  EXPECT_EQ(Count(out), 5 * 8);
  EXPECT_EQ(out.at<uint8_t>(6, 0), 255);
  // In place and radius 0.
  DilateSquare(edge, 0, &edge, &tmp);
  EXPECT_EQ(Count(edge), 60);
  DilateSquare(edge, 1, &edge, &tmp);
  EXPECT_EQ(Count(edge), 7 * 12);
  // Against OpenCV's dilation with the same square (border value 0).
  cv::Mat rnd(40, 50, CV_8UC1);
  cv::RNG rng(9);
  rng.fill(rnd, cv::RNG::UNIFORM, 0, 100);
  rnd = rnd > 95;
  cv::Mat ours, theirs;
  DilateSquare(rnd, 3, &ours, &tmp);
  cv::dilate(rnd, theirs, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(7, 7)),
             cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  EXPECT_EQ(cv::countNonZero(ours != theirs), 0);
  ErodeSquare(theirs, 3, &ours, &tmp);
  cv::Mat theirs_e;
  cv::erode(theirs, theirs_e, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(7, 7)),
            cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  EXPECT_EQ(cv::countNonZero(ours != theirs_e), 0);
}

// The row-doubling and running-count morphology against OpenCV's (same squares, the same
// outside values) for every radius the detector's defaults use and more, on random masks of a
// width that is not a multiple of any vector size.
TEST(MorphologyTest, EveryRadiusMatchesOpenCv) {
  cv::RNG rng(21);
  cv::Mat tmp, ours;
  for (int r = 1; r <= 9; ++r) {
    for (int density : {3, 40, 90}) {  // percent of set pixels
      cv::Mat rnd(37 + 5 * r, 53 + 7 * r, CV_8UC1);
      rng.fill(rnd, cv::RNG::UNIFORM, 0, 100);
      rnd = rnd < density;
      const cv::Mat square =
          cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * r + 1, 2 * r + 1));
      cv::Mat theirs;
      DilateSquare(rnd, r, &ours, &tmp);
      cv::dilate(rnd, theirs, square, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
      EXPECT_EQ(cv::countNonZero(ours != theirs), 0) << "dilate r " << r << " density " << density;
      ErodeSquare(rnd, r, &ours, &tmp);
      cv::erode(rnd, theirs, square, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(255));
      EXPECT_EQ(cv::countNonZero(ours != theirs), 0) << "erode r " << r << " density " << density;
    }
  }
}

// The run-based labelling against OpenCV's connected components (8-connected) on random masks
// whose blobs join only through diagonals and U shapes (a run that merges two earlier sets): the
// same partition (a one-to-one map between the label images), the same areas and boxes, and our
// labels numbered in raster order of each component's first pixel.
TEST(ChangeDetectorTest, RegionsMatchOpenCvConnectedComponents) {
  ChangeDetectorOptions opt;
  opt.open_radius = 0;
  opt.close_radius = 0;
  opt.min_region_area = 1;
  opt.dilate_margin = 0;
  opt.normalise_gain = false;
  const cv::Mat bg(kH, kW, CV_8UC3, cv::Scalar(60, 60, 60));
  ChangeDetector det("cam0", kW, kH, opt);
  det.SetBackground({bg});
  cv::RNG rng(5);
  ChangeResult res;
  for (int trial = 0; trial < 6; ++trial) {
    cv::Mat pattern(kH, kW, CV_8UC1);
    rng.fill(pattern, cv::RNG::UNIFORM, 0, 100);
    pattern = pattern < 30 + 10 * trial;  // from isolated pixels to one large component
    cv::Mat frame = bg.clone();
    frame.setTo(kObjectColour, pattern);
    det.Detect(frame, &res);
    ASSERT_EQ(cv::countNonZero(res.dilated != pattern), 0);
    cv::Mat cv_labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(pattern, cv_labels, stats, centroids, 8, CV_32S);
    ASSERT_EQ(static_cast<int>(res.regions.size()), n - 1) << "trial " << trial;
    std::vector<int> to_cv(n, -1), to_ours(n, -1);
    int next_first = 1;  // raster order of first pixels
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        const int a = res.labels.at<int32_t>(y, x), b = cv_labels.at<int32_t>(y, x);
        ASSERT_EQ(a == 0, b == 0);
        if (a == 0) continue;
        if (to_cv[a] < 0) {
          ASSERT_EQ(a, next_first) << "labels not in raster order, trial " << trial;
          ++next_first;
          to_cv[a] = b;
          ASSERT_LT(to_ours[b], 0) << "two of our labels for one OpenCV component";
          to_ours[b] = a;
        }
        ASSERT_EQ(to_cv[a], b) << "one of our labels over two OpenCV components";
      }
    for (int a = 1; a < n; ++a) {
      const ChangeRegion& r = res.regions[a - 1];
      const int b = to_cv[a];
      EXPECT_EQ(r.label, a);
      EXPECT_EQ(r.area, stats.at<int>(b, cv::CC_STAT_AREA));
      EXPECT_EQ(r.changed_area, r.area);
      EXPECT_EQ(
          r.box,
          cv::Rect(stats.at<int>(b, cv::CC_STAT_LEFT), stats.at<int>(b, cv::CC_STAT_TOP),
                   stats.at<int>(b, cv::CC_STAT_WIDTH), stats.at<int>(b, cv::CC_STAT_HEIGHT)));
    }
    EXPECT_EQ(res.dilated_pixels, cv::countNonZero(pattern));
  }
}

TEST(RemapMaskTest, ShiftMapsNearestNeighbour) {
  cv::Mat mask = cv::Mat::zeros(30, 40, CV_8UC1);
  mask(cv::Rect(10, 5, 8, 6)).setTo(255);
  cv::Mat map1(30, 40, CV_32FC1), map2(30, 40, CV_32FC1);
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) {
      map1.at<float>(y, x) = x + 5.3f;  // out(x, y) = mask(x + 5, y - 2), nearest
      map2.at<float>(y, x) = y - 2.2f;
    }
  cv::Mat out;
  RemapMask(mask, map1, map2, &out);
  ASSERT_EQ(out.size(), mask.size());
  EXPECT_EQ(Count(out), 48);
  EXPECT_EQ(Count(out(cv::Rect(5, 7, 8, 6))), 48);
  // The packed fixed-point maps convertMaps makes give the same answer.
  cv::Mat m1, m2;
  cv::convertMaps(map1, map2, m1, m2, CV_16SC2, /*nninterpolation=*/true);
  cv::Mat out2;
  RemapMask(mask, m1, cv::Mat(), &out2);
  EXPECT_EQ(cv::countNonZero(out != out2), 0);

  // Label images keep their labels.
  cv::Mat labels = cv::Mat::zeros(30, 40, CV_32SC1);
  labels(cv::Rect(10, 5, 8, 6)).setTo(70001);
  cv::Mat out_labels;
  RemapMask(labels, map1, map2, &out_labels);
  ASSERT_EQ(out_labels.type(), CV_32SC1);
  EXPECT_EQ(cv::countNonZero(out_labels == 70001), 48);
  EXPECT_EQ(cv::countNonZero((out_labels == 70001) != out), 0);

  EXPECT_THROW(RemapMask(cv::Mat(30, 40, CV_8UC3), map1, map2, &out2), InputError);
  EXPECT_THROW(RemapMask(cv::Mat(30, 40, CV_32FC1), map1, map2, &out2), InputError);
  EXPECT_THROW(RemapMask(mask, map1, map2(cv::Rect(0, 0, 10, 10)), &out2), InputError);
  EXPECT_THROW(RemapMask(mask, cv::Mat(), map2, &out2), InputError);
}

// ------------------------------------------------------------------------------------------------
// Tracking.

TEST(RegionTrackerTest, PersistingRegionKeepsItsIdAndVanishedIsRemoved) {
  const cv::Mat bg = MakeBackground(8);
  ChangeDetector det = LearnedDetector(bg);
  RegionTracker tracker;
  ChangeResult res;
  std::vector<uint32_t> removed;
  uint32_t moving_id = 0, still_id = 0;
  for (int i = 0; i < 6; ++i) {
    cv::Mat f = bg.clone();
    DrawObject(&f, cv::Rect(20 + 8 * i, 60, 40, 40));  // moving 8 px a frame
    DrawObject(&f, cv::Rect(240, 160, 30, 30));        // staying
    det.Detect(AddNoise(f, 60 + i), &res);
    tracker.Update(&res.regions, &removed);
    ASSERT_EQ(res.regions.size(), 2u) << "frame " << i;
    EXPECT_TRUE(removed.empty()) << "frame " << i;
    if (i == 0) {
      moving_id = res.regions[0].id;
      still_id = res.regions[1].id;
      EXPECT_NE(moving_id, still_id);
    }
    EXPECT_EQ(res.regions[0].id, moving_id) << "frame " << i;
    EXPECT_EQ(res.regions[1].id, still_id) << "frame " << i;
  }
  // The moving object leaves the view; the other stays.
  cv::Mat f = bg.clone();
  DrawObject(&f, cv::Rect(240, 160, 30, 30));
  det.Detect(AddNoise(f, 99), &res);
  tracker.Update(&res.regions, &removed);
  ASSERT_EQ(res.regions.size(), 1u);
  EXPECT_EQ(res.regions[0].id, still_id);
  EXPECT_EQ(removed, std::vector<uint32_t>{moving_id});
  // Everything gone.
  det.Detect(AddNoise(bg, 100), &res);
  tracker.Update(&res.regions, &removed);
  EXPECT_TRUE(res.regions.empty());
  EXPECT_EQ(removed, std::vector<uint32_t>{still_id});
  det.Detect(AddNoise(bg, 101), &res);
  tracker.Update(&res.regions, &removed);
  EXPECT_TRUE(removed.empty());
  // A new object gets a fresh id (never reused).
  f = bg.clone();
  DrawObject(&f, cv::Rect(20, 60, 40, 40));
  det.Detect(AddNoise(f, 102), &res);
  tracker.Update(&res.regions, &removed);
  ASSERT_EQ(res.regions.size(), 1u);
  EXPECT_GT(res.regions[0].id, std::max(moving_id, still_id));
}

TEST(RegionTrackerTest, SplitMergeAndReset) {
  RegionTracker tracker;
  std::vector<uint32_t> removed;
  std::vector<ChangeRegion> r(1);
  r[0].box = cv::Rect(0, 0, 100, 20);
  tracker.Update(&r, &removed);
  const uint32_t a = r[0].id;
  // Split into a larger and a smaller part: the larger keeps the id.
  r.resize(2);
  r[0].box = cv::Rect(0, 0, 30, 20);
  r[1].box = cv::Rect(40, 0, 60, 20);
  tracker.Update(&r, &removed);
  EXPECT_EQ(r[1].id, a);
  EXPECT_NE(r[0].id, a);
  const uint32_t b = r[0].id;
  EXPECT_TRUE(removed.empty());
  // Merge again: the best-overlapping id (a) survives, b is removed.
  r.resize(1);
  r[0].box = cv::Rect(0, 0, 100, 20);
  tracker.Update(&r, &removed);
  EXPECT_EQ(r[0].id, a);
  EXPECT_EQ(removed, std::vector<uint32_t>{b});
  tracker.Reset();
  tracker.Update(&r, &removed);
  EXPECT_EQ(removed, std::vector<uint32_t>{a});
  EXPECT_NE(r[0].id, a);
  RegionTrackerOptions bad;
  bad.min_iou = 0;
  EXPECT_THROW(RegionTracker{bad}, InputError);
}

// ------------------------------------------------------------------------------------------------
// The synthetic docking scene: the background (the scene without its moving objects) is learned
// from rendered frames with independent sensor noise; frames with the arm are compared with the
// renderer's object-id mask (ground truth of what moved).

// Measured (cam2, frames 9/14/20, shadows rendered): recall 0.985 / 0.980 / 0.942 (the suppressed
// pixels are arm pixels whose colour is a darker version of the table's), false positives 0 (the
// shadows, ~0.5 of the mask without suppression, are gone), no GT pixel outside the dilated mask.
constexpr double kShadowSuppressedMinRecall = 0.92;
constexpr double kShadowSuppressedMaxFalsePositive = 0.005;

struct RenderedScene {
  std::unique_ptr<Scene> full, background;
  std::unique_ptr<Renderer> full_renderer, background_renderer;
};

RenderedScene MakeRenderedScene() {
  RenderedScene s;
  s.full = std::make_unique<Scene>(LoadScene(std::string(TP_SCENES_DIR) + "/docking_remote.yaml"));
  s.background = std::make_unique<Scene>(*s.full);
  auto& objs = s.background->objects;
  objs.erase(std::remove_if(objs.begin(), objs.end(),
                            [&](const SceneObject& o) { return s.full->IsDynamic(o.frame); }),
             objs.end());
  s.full_renderer = std::make_unique<Renderer>(*s.full);
  s.background_renderer = std::make_unique<Renderer>(*s.background);
  return s;
}

struct GtScore {
  double recall = 0;          // |mask & GT| / |GT|
  double false_positive = 0;  // |mask \ dilate(GT, tol)| / |mask|
  // |mask \ dilate(GT | image changed, tol)| / |mask|: mask pixels where nothing in the image
  // changed. "Image changed" = the noise-free renders with and without the moving objects (same
  // time, same light and shadows) differ by more than kImageChangeLevels in some channel, so a cast
  // shadow is change here and only a detection over an unchanged image counts.
  double false_positive_unchanged = 0;
  double dilated_miss = 0;  // |GT \ dilated| / |GT|
  int gt_pixels = 0;
};

// Two noise-free renders of an unchanged surface differ by 8-bit rounding only (0-1 levels).
constexpr int kImageChangeLevels = 2;

// Learns cam's background from 5 renders of the static scene, then scores `frames`; with a tracker,
// also tracks the regions and returns the id of the largest region per frame in *ids.
void RenderedSceneCheck(bool shadows, const char* camera, ChangeDetectorOptions opt,
                        const std::vector<int>& frames, std::vector<GtScore>* scores,
                        std::vector<uint32_t>* ids = nullptr) {
  RenderedScene s = MakeRenderedScene();
  RenderOptions ro;
  ro.shadows = shadows;
  RenderOutput out;
  const SceneCamera& cam = s.full->camera(camera);
  opt.learn_frames = 5;
  RegionTracker tracker;
  std::vector<uint32_t> removed;
  ChangeDetector det(camera, cam.camera.width(), cam.camera.height(), opt);
  for (int i = 0; i < opt.learn_frames; ++i) {
    s.background_renderer->RenderCamera(camera, 1000 + i, ro, &out);
    det.LearnBackground(out.image);
  }
  ASSERT_TRUE(det.ready());
  std::set<int> dynamic_ids;
  for (const SceneObject& o : s.full->objects)
    if (s.full->IsDynamic(o.frame)) dynamic_ids.insert(o.id);
  ChangeResult res;
  for (int frame : frames) {
    s.full_renderer->SetTime(s.full->TimeOfFrame(frame));
    s.full_renderer->RenderCamera(camera, frame, ro, &out);
    cv::Mat gt = cv::Mat::zeros(out.mask.size(), CV_8UC1);
    for (int y = 0; y < gt.rows; ++y)
      for (int x = 0; x < gt.cols; ++x)
        if (dynamic_ids.count(out.mask.at<uint8_t>(y, x))) gt.at<uint8_t>(y, x) = 255;
    // What really changed in the image: the noise-free renders with and without the moving objects.
    RenderOptions clean = ro;
    clean.sensor_effects = false;
    RenderOutput with_objects, without_objects;
    s.full_renderer->RenderCamera(camera, frame, clean, &with_objects);
    s.background_renderer->RenderCamera(camera, frame, clean, &without_objects);
    cv::Mat d3, ch[3], diff;
    cv::absdiff(with_objects.image, without_objects.image, d3);
    cv::split(d3, ch);
    cv::max(ch[0], ch[1], diff);
    cv::max(diff, ch[2], diff);  // the largest change over the three channels
    const cv::Mat changed = (diff > kImageChangeLevels) | gt;
    det.Detect(out.image, &res);
    // Edge pixels are antialiased and blurred; the closing may fill by close_radius.
    const int kTolPx = opt.close_radius + 1;
    GtScore sc;
    sc.gt_pixels = Count(gt);
    cv::Mat hit;
    cv::bitwise_and(res.mask, gt, hit);
    sc.recall = sc.gt_pixels ? static_cast<double>(Count(hit)) / sc.gt_pixels : 1.0;
    const int n = Count(res.mask);
    sc.false_positive =
        n ? static_cast<double>(CountOutside(res.mask, Dilated(gt, kTolPx))) / n : 0.0;
    sc.false_positive_unchanged =
        n ? static_cast<double>(CountOutside(res.mask, Dilated(changed, kTolPx))) / n : 0.0;
    sc.dilated_miss =
        sc.gt_pixels ? static_cast<double>(CountOutside(gt, res.dilated)) / sc.gt_pixels : 0.0;
    std::printf(
        "[ rendered ] %s frame %d shadows %d suppress %d: GT %d px, mask %d px, recall %.4f, false "
        "positive %.4f (over an unchanged image %.4f), GT outside dilated %.5f, regions %zu, gain "
        "%.4f, shadow px %d\n",
        camera, frame, shadows ? 1 : 0, opt.suppress_shadows ? 1 : 0, sc.gt_pixels, n, sc.recall,
        sc.false_positive, sc.false_positive_unchanged, sc.dilated_miss, res.regions.size(),
        res.gain, res.shadow_pixels);
    if (ids != nullptr) {
      tracker.Update(&res.regions, &removed);
      const auto largest = std::max_element(
          res.regions.begin(), res.regions.end(),
          [](const ChangeRegion& a, const ChangeRegion& b) { return a.area < b.area; });
      ids->push_back(largest == res.regions.end() ? 0 : largest->id);
    }
    scores->push_back(sc);
  }
}

TEST(ChangeDetectorRenderedTest, DockingArmAgainstGroundTruthMask) {
  std::vector<GtScore> scores;
  RenderedSceneCheck(/*shadows=*/false, "cam0", ChangeDetectorOptions{}, {9, 14, 20}, &scores);
  ASSERT_EQ(scores.size(), 3u);
  // Measured (cam0, frames 9/14/20, 7k-13k GT pixels): recall 0.9994 / 1 / 1, false positives 0,
  // no GT pixel outside the dilated mask. Bounds leave room for a changed renderer or noise model:
  constexpr double kMinRecall = 0.99;  // a few antialiased/blurred edge pixels of low contrast
  constexpr double kMaxFalsePositive = 0.005;  // outside the GT dilated by close_radius + 1
  constexpr double kMaxDilatedMiss = 0.001;    // GT pixels where depth would not be computed
  for (const GtScore& sc : scores) {
    ASSERT_GT(sc.gt_pixels, 1000);  // the arm is in view in these frames
    EXPECT_GE(sc.recall, kMinRecall);
    EXPECT_LE(sc.false_positive, kMaxFalsePositive);
    EXPECT_LE(sc.false_positive_unchanged, kMaxFalsePositive);
    EXPECT_LE(sc.dilated_miss, kMaxDilatedMiss);
  }
}

TEST(ChangeDetectorRenderedTest, DockingArmWithShadows) {
  std::vector<GtScore> scores;
  RenderedSceneCheck(/*shadows=*/true, "cam2", ChangeDetectorOptions{}, {9, 14, 20}, &scores);
  ASSERT_EQ(scores.size(), 3u);
  // Measured (cam2, frames 9/14/20): recall 0.998-0.999. The arm's cast shadow on the table is a
  // real image change outside the arm's own pixels (about as many pixels as the arm: "false
  // positive" 0.476-0.496 against the object mask). Against what changed in the image (object or
  // shadow) the detector fires nowhere else: 0 of the mask over an unchanged image.
  //  - kMaxFalsePositiveUnchanged (0.005): as without shadows.
  //  - kMaxShadowShare (0.52): the shadow's share of the mask may not grow past the measured 0.496
  //    by more than ~5 % of it (the mask would then hold more than the arm and its shadow).
  constexpr double kMinRecall = 0.99;
  constexpr double kMaxFalsePositiveUnchanged = 0.005;
  constexpr double kMaxShadowShare = 0.52;
  for (const GtScore& sc : scores) {
    ASSERT_GT(sc.gt_pixels, 1000);
    EXPECT_GE(sc.recall, kMinRecall);
    EXPECT_LE(sc.dilated_miss, 0.001);
    EXPECT_LE(sc.false_positive_unchanged, kMaxFalsePositiveUnchanged);
    EXPECT_LE(sc.false_positive, kMaxShadowShare);
  }
}

TEST(ChangeDetectorRenderedTest, DockingArmShadowsSuppressed) {
  ChangeDetectorOptions opt;
  opt.suppress_shadows = true;
  std::vector<GtScore> scores;
  RenderedSceneCheck(/*shadows=*/true, "cam2", opt, {9, 14, 20}, &scores);
  ASSERT_EQ(scores.size(), 3u);
  for (const GtScore& sc : scores) {
    ASSERT_GT(sc.gt_pixels, 1000);
    EXPECT_GE(sc.recall, kShadowSuppressedMinRecall);
    EXPECT_LE(sc.false_positive, kShadowSuppressedMaxFalsePositive);
    EXPECT_LE(sc.false_positive_unchanged, kShadowSuppressedMaxFalsePositive);
    EXPECT_LE(sc.dilated_miss, 0.001);
  }
}

// The arm over consecutive frames (0.1 s apart) keeps one region id.
TEST(ChangeDetectorRenderedTest, DockingArmKeepsItsRegionId) {
  std::vector<GtScore> scores;
  std::vector<uint32_t> ids;
  RenderedSceneCheck(/*shadows=*/false, "cam0", ChangeDetectorOptions{}, {10, 11, 12, 13}, &scores,
                     &ids);
  ASSERT_EQ(ids.size(), 4u);
  EXPECT_NE(ids[0], 0u);
  for (uint32_t id : ids) EXPECT_EQ(id, ids[0]);
}

// A synthetic cast shadow (the background darkened to 50 % over a patch) is change without
// suppression and is explained as shadow with it; a real object next to it stays.
TEST(ChangeDetectorTest, ShadowSuppression) {
  const cv::Mat bg =
      MakeBackground(10) + cv::Scalar::all(60);  // bright enough for a ratio (80..180)
  cv::Mat frame = bg.clone();
  const cv::Rect shadow(30, 40, 80, 60), object(200, 100, 40, 40);
  frame(shadow).convertTo(frame(shadow), CV_8UC3, 0.5);
  DrawObject(&frame, object);
  ChangeResult res;
  {
    ChangeDetector det = LearnedDetector(bg);
    det.Detect(AddNoise(frame, 21), &res);
    EXPECT_EQ(res.regions.size(), 2u);
    EXPECT_EQ(res.changed_pixels, shadow.area() + object.area());
  }
  {
    ChangeDetectorOptions opt;
    opt.suppress_shadows = true;
    ChangeDetector det = LearnedDetector(bg, opt);
    det.Detect(AddNoise(frame, 21), &res);
    ASSERT_EQ(res.regions.size(), 1u);
    EXPECT_EQ(res.changed_pixels, object.area());
    EXPECT_EQ(res.shadow_pixels, shadow.area());
  }
  ChangeDetectorOptions bad;
  bad.shadow_min_ratio = 0.9;
  bad.shadow_max_ratio = 0.5;
  EXPECT_THROW(ChangeDetector("cam0", kW, kH, bad), InputError);
}

// As tp_acquire uses it: the background learned from the stream's own first frames (the docking
// scene as rendered, shadows and sensor noise on; the arm is out of every reference camera's view
// in frames 0-4), then frames with the arm and frames after it left.
TEST(ChangeDetectorRenderedTest, LearnsFromTheStreamsFirstFrames) {
  RenderedScene s = MakeRenderedScene();
  const RenderOptions ro;  // as the scene says
  RenderOutput out;
  const SceneCamera& cam = s.full->camera("cam0");
  ChangeDetector det("cam0", cam.camera.width(), cam.camera.height());
  std::set<int> dynamic_ids;
  for (const SceneObject& o : s.full->objects)
    if (s.full->IsDynamic(o.frame)) dynamic_ids.insert(o.id);
  auto arm_pixels = [&](const cv::Mat& mask) {
    int n = 0;
    for (size_t i = 0; i < mask.total(); ++i) n += dynamic_ids.count(mask.data[i]) ? 1 : 0;
    return n;
  };
  // Ground truth of what changed against what was learned: where the noise-free render differs from
  // the mean of the noise-free renders of the learning frames by more than the detector's floor
  // (8 grey levels), plus the arm's own pixels. (The arm is out of view in frames 0-4 but its cast
  // shadow is not: it moves through the learned background and leaves it again.)
  RenderOptions clean;
  clean.sensor_effects = false;
  RenderOutput lit;
  cv::Mat learned_mean = cv::Mat::zeros(cam.camera.height(), cam.camera.width(), CV_32FC3);
  int frame = 0;
  for (; !det.ready(); ++frame) {
    s.full_renderer->SetTime(s.full->TimeOfFrame(frame));
    s.full_renderer->RenderCamera("cam0", frame, ro, &out);
    ASSERT_EQ(arm_pixels(out.mask), 0) << "frame " << frame;
    det.LearnBackground(out.image);
    s.full_renderer->RenderCamera("cam0", frame, clean, &lit);
    cv::accumulate(lit.image, learned_mean);
  }
  EXPECT_EQ(frame, det.options().learn_frames);
  learned_mean /= frame;
  ChangeResult res;
  for (int f : {14, 27, 28, 29}) {
    s.full_renderer->SetTime(s.full->TimeOfFrame(f));
    s.full_renderer->RenderCamera("cam0", f, ro, &out);
    s.full_renderer->RenderCamera("cam0", f, clean, &lit);
    cv::Mat diff, shadow, lit_f;
    lit.image.convertTo(lit_f, CV_32FC3);
    cv::absdiff(lit_f, learned_mean, diff);
    cv::Mat ch[3];
    cv::split(diff, ch);
    shadow = cv::max(cv::max(ch[0], ch[1]), ch[2]) > 8;
    cv::Mat gt = shadow.clone();
    for (size_t i = 0; i < gt.total(); ++i)
      if (dynamic_ids.count(out.mask.data[i])) gt.data[i] = 255;
    det.Detect(out.image, &res);
    const int arm = arm_pixels(out.mask);
    const int gt_pixels = Count(gt);
    constexpr int kTolPx = 3;  // close_radius + 1, as above
    const int outside = CountOutside(res.mask, Dilated(gt, kTolPx));
    std::printf(
        "[ rendered ] stream cam0 frame %d: arm %d px, arm+shadow %d px, changed %d px (%d outside "
        "the dilated truth), regions %zu\n",
        f, arm, gt_pixels, res.changed_pixels, outside, res.regions.size());
    EXPECT_LE(outside, 0.005 * std::max(1, res.changed_pixels)) << "frame " << f;
    cv::Mat arm_mask = cv::Mat::zeros(gt.size(), CV_8UC1);
    for (size_t i = 0; i < gt.total(); ++i)
      if (dynamic_ids.count(out.mask.data[i])) arm_mask.data[i] = 255;
    cv::Mat hit;
    cv::bitwise_and(res.mask, arm_mask, hit);
    if (arm > 0) {
      EXPECT_GE(Count(hit), 0.99 * arm) << "frame " << f;
    }
    // Not asserted: recall of the shadow part. The arm's shadow sweeps through the view during the
    // learning frames, so the learned sigma there is large and the detector is (rightly, by its
    // model) less sensitive in that strip; a background given with SetBackground has no such strip.
  }
  // After the arm and the part of its shadow that was not in the learning frames have left:
  // nothing.
  EXPECT_TRUE(res.regions.empty());
}

}  // namespace
}  // namespace tp::acq
