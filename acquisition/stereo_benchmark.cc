// Matcher kernels against OpenCV's StereoBM/StereoSGBM on the same 640x480 images, one thread.
// Images: a blurred random texture (fixed seed) and its partners shifted by a known disparity: pair
// 0 horizontally; pair 1 vertically by the same disparity (what the affine rectification of an
// L-shaped triple gives: shift1 = (0, -1)) or by 0.8355 of it (square pixels: the general kernels).
#include <benchmark/benchmark.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "acquisition/stereo_matcher.h"

namespace {

struct Images {
  cv::Mat ref, p0, p1, p1_frac;
  Images() {
    cv::setNumThreads(1);
    cv::Mat noise(480 + 200, 640 + 200, CV_8UC1);
    cv::RNG rng(7);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
    cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.2);
    const int d = 30;
    ref = noise(cv::Rect(100, 100, 640, 480)).clone();
    p0 = noise(cv::Rect(100 + d, 100, 640, 480)).clone();  // x_partner = x - d
    p1 = noise(cv::Rect(100, 100 - d, 640, 480)).clone();  // y_partner = y + d: shift1 = (0, -1)
    cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, 100, 0, 1, 100 - 0.8355 * d);
    cv::warpAffine(noise, p1_frac, m, cv::Size(640, 480), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP);
  }
};
const Images& Get() {
  static Images im;
  return im;
}

void BM_OursFastTrinocular64(benchmark::State& state) {
  const Images& im = Get();
  tp::acq::StereoOptions o = tp::acq::StereoOptions::Defaults(tp::acq::StereoMode::kFast);
  o.num_disparities = 64;
  o.use_partner1 = state.range(0) != 0;
  tp::acq::TrinocularMatcher m(o);
  cv::Mat disp;
  for (auto _ : state) m.Compute(im.ref, im.p0, im.p1, {0, -1}, {}, &disp);
}
BENCHMARK(BM_OursFastTrinocular64)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// Square-pixel rectification: fractional second baseline, the general (phase) kernels.
void BM_OursFastTrinocular64Fractional(benchmark::State& state) {
  const Images& im = Get();
  tp::acq::StereoOptions o = tp::acq::StereoOptions::Defaults(tp::acq::StereoMode::kFast);
  o.num_disparities = 64;
  tp::acq::TrinocularMatcher m(o);
  cv::Mat disp;
  for (auto _ : state) m.Compute(im.ref, im.p0, im.p1_frac, {0, -0.8355}, {}, &disp);
}
BENCHMARK(BM_OursFastTrinocular64Fractional)->Unit(benchmark::kMillisecond);

void BM_OursQualityTrinocular64(benchmark::State& state) {
  const Images& im = Get();
  tp::acq::StereoOptions o = tp::acq::StereoOptions::Defaults(tp::acq::StereoMode::kQuality);
  o.num_disparities = 64;
  tp::acq::TrinocularMatcher m(o);
  cv::Mat disp;
  for (auto _ : state) m.Compute(im.ref, im.p0, im.p1, {0, -1}, {}, &disp);
}
BENCHMARK(BM_OursQualityTrinocular64)->Unit(benchmark::kMillisecond);

void BM_OpenCvBm(benchmark::State& state) {
  const Images& im = Get();
  auto bm = cv::StereoBM::create(static_cast<int>(state.range(0)), 9);
  cv::Mat d16;
  for (auto _ : state) bm->compute(im.ref, im.p0, d16);
}
BENCHMARK(BM_OpenCvBm)->Arg(128)->Arg(64)->Unit(benchmark::kMillisecond);

void BM_OpenCvSgbm64(benchmark::State& state) {
  const Images& im = Get();
  auto sg = cv::StereoSGBM::create(0, 64, 5, 200, 800, 1, 0, 10, 100, 2, cv::StereoSGBM::MODE_SGBM);
  cv::Mat d16;
  for (auto _ : state) sg->compute(im.ref, im.p0, d16);
}
BENCHMARK(BM_OpenCvSgbm64)->Unit(benchmark::kMillisecond);

}  // namespace

namespace {
// The per-frame fixed cost (padding, window statistics, line images) with one tiny ROI, and a
// quarter of the image as one ROI.
void BM_OursFastRoi(benchmark::State& state) {
  const Images& im = Get();
  tp::acq::StereoOptions o = tp::acq::StereoOptions::Defaults(tp::acq::StereoMode::kFast);
  o.num_disparities = 64;
  tp::acq::TrinocularMatcher m(o);
  cv::Mat disp;
  const int side = static_cast<int>(state.range(0));
  const std::vector<cv::Rect> rois = {cv::Rect(320 - side / 2, 240 - side / 2, side, side * 3 / 4)};
  for (auto _ : state) m.Compute(im.ref, im.p0, im.p1, {0, -1}, rois, &disp);
}
BENCHMARK(BM_OursFastRoi)->Arg(16)->Arg(320)->Unit(benchmark::kMillisecond);
}  // namespace

BENCHMARK_MAIN();
