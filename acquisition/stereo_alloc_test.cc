// The matcher allocates nothing after its first frame of a given size and disparity range (the
// issue's memory target), in both modes and both kernel families; its buffers are reported.
#include <execinfo.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "acquisition/stereo_matcher.h"
#include "core/malloc_counter.h"

namespace tp::acq {
namespace {

struct Images {
  cv::Mat ref, p0, p1;
};

Images MakeImages(int seed) {
  cv::Mat noise(480 + 200, 640 + 200, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.2);
  Images im;
  im.ref = noise(cv::Rect(100, 100, 640, 480)).clone();
  im.p0 = noise(cv::Rect(130, 100, 640, 480)).clone();
  im.p1 = noise(cv::Rect(100, 70, 640, 480)).clone();
  return im;
}

TEST(StereoAllocTest, NoAllocationAfterTheFirstFrame) {
  const Images a = MakeImages(1), b = MakeImages(2);
  for (StereoMode mode : {StereoMode::kFast, StereoMode::kQuality})
    for (bool general : {false, true}) {
      StereoOptions o = StereoOptions::Defaults(mode);
      o.num_disparities = 48;
      o.general_path = general;
      TrinocularMatcher m(o);
      cv::Mat disp;
      const std::vector<cv::Rect> rois = {cv::Rect(200, 100, 160, 120),
                                          cv::Rect(40, 300, 300, 100)};
      m.Compute(a.ref, a.p0, a.p1, {0, -1}, rois, &disp);  // first frame: buffers sized
      const uchar* data = disp.data;
      int64_t allocations = 0;
      {
        tp::testing::MallocCounter counter;
        if (std::getenv("TP_ALLOC_BACKTRACE"))
          tp::testing::g_on_allocation = [] {
            tp::testing::g_count_allocations = false;
            void* frames[12];
            const int n = backtrace(frames, 12);
            backtrace_symbols_fd(frames, n, 2);
            tp::testing::g_count_allocations = true;
          };
        for (int i = 0; i < 3; ++i) {
          const Images& im = i % 2 ? a : b;
          m.Compute(im.ref, im.p0, im.p1, {0, -1}, rois, &disp);
        }
        allocations = counter.count();
      }
      EXPECT_EQ(allocations, 0) << (mode == StereoMode::kFast ? "fast" : "quality")
                                << (general ? " general" : " lines");
      EXPECT_EQ(disp.data, data);
      EXPECT_GT(m.stats().valid, 1000);
      std::printf("[measured] %s %s: buffers %.1f MB\n",
                  mode == StereoMode::kFast ? "fast" : "quality",
                  general ? "phase kernels" : "line kernels", m.buffer_bytes() / 1048576.0);
    }
}

// As in the pipeline, the regions of interest move and change size and number from frame to frame
// (fixed seed). After one frame over the whole image (the largest region), none allocates.
TEST(StereoAllocTest, NoAllocationWhenTheRoisChange) {
  const Images a = MakeImages(1), b = MakeImages(2);
  for (StereoMode mode : {StereoMode::kFast, StereoMode::kQuality}) {
    StereoOptions o = StereoOptions::Defaults(mode);
    o.num_disparities = 48;
    TrinocularMatcher m(o);
    cv::Mat disp;
    m.Compute(a.ref, a.p0, a.p1, {0, -1}, {}, &disp);  // the whole image: buffers sized
    cv::RNG rng(11);
    std::vector<std::vector<cv::Rect>> frames(6);
    for (auto& rois : frames) {
      const int n = rng.uniform(1, 4);
      for (int k = 0; k < n; ++k) {
        const int w = rng.uniform(16, 400), h = rng.uniform(16, 300);
        rois.emplace_back(rng.uniform(0, 640 - w), rng.uniform(0, 480 - h), w, h);
      }
    }
    int64_t allocations = 0, computed = 0;
    {
      tp::testing::MallocCounter counter;
      for (size_t i = 0; i < frames.size(); ++i) {
        const Images& im = i % 2 ? a : b;
        m.Compute(im.ref, im.p0, im.p1, {0, -1}, frames[i], &disp);
        computed += m.stats().computed;
      }
      allocations = counter.count();
    }
    EXPECT_EQ(allocations, 0) << (mode == StereoMode::kFast ? "fast" : "quality");
    EXPECT_GT(computed, 6 * 16 * 16);  // the regions were matched
  }
}

TEST(StereoAllocTest, CounterSeesAllocations) {
  tp::testing::MallocCounter counter;
  cv::Mat m(10, 10, CV_8UC1);
  std::vector<int> v(10);
  EXPECT_GE(counter.count(), 2);
}

}  // namespace
}  // namespace tp::acq
