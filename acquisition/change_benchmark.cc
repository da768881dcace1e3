// Change detection of one 640x480 BGR view against its learned background, ours against the same
// chain built from OpenCV calls, one thread, on the same images (about 20 % of the view changed).
// The peer: per-channel |I - g mu| > max(g k sigma, min_abs) with cv::absdiff / cv::compare, the
// channels OR-ed, cv::erode / cv::dilate with the same squares (opening 1, closing 2, dilation 8),
// cv::connectedComponentsWithStats (8-connected) for the minimum area and for the regions. Both
// use the gain our detector estimates for the frame (the peer is given it).
#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "acquisition/change_detector.h"

namespace {

struct Scene {
  cv::Mat background, frame;
  tp::acq::ChangeDetector detector{"cam0", 640, 480};
  cv::Mat mean, threshold;  // CV_32FC3: the model's mean and k * max(sigma, floor)
  Scene() {
    cv::setNumThreads(1);
    background.create(480, 640, CV_8UC3);
    cv::RNG rng(3);
    rng.fill(background, cv::RNG::UNIFORM, 0, 255);
    cv::GaussianBlur(background, background, cv::Size(0, 0), 2.0);
    for (int i = 0; i < detector.options().learn_frames; ++i) {
      cv::Mat noise(480, 640, CV_16SC3), f;
      rng.fill(noise, cv::RNG::NORMAL, 0, 1.5);
      cv::add(background, noise, f, cv::noArray(), CV_8UC3);
      detector.LearnBackground(f);
    }
    frame = background.clone();
    cv::rectangle(frame, cv::Rect(200, 100, 240, 200), cv::Scalar(40, 200, 90), -1);  // 16 %
    for (int k = 0; k < 12; ++k)
      cv::circle(frame, cv::Point(rng.uniform(0, 640), rng.uniform(0, 480)), rng.uniform(3, 25),
                 cv::Scalar(220, 60, 30), -1);
    mean = detector.model().mean();
    const tp::acq::ChangeDetectorOptions& o = detector.options();
    cv::Mat var = detector.model().m2() / (detector.model().frames() - 1);
    cv::max(var, o.sigma_floor * o.sigma_floor, var);
    cv::sqrt(var, threshold);
    threshold *= o.k_sigma;
  }
};
Scene& Get() {
  static Scene s;
  return s;
}

void BM_OursChangeDetect(benchmark::State& state) {
  Scene& s = Get();
  tp::acq::ChangeResult r;
  for (auto _ : state) s.detector.Detect(s.frame, &r);
  state.counters["changed_pct"] = 100.0 * r.dilated_pixels / (640.0 * 480.0);
  state.counters["regions"] = static_cast<double>(r.regions.size());
}
BENCHMARK(BM_OursChangeDetect)->Unit(benchmark::kMillisecond);

void BM_OpenCvChangePeer(benchmark::State& state) {
  Scene& s = Get();
  tp::acq::ChangeResult ours;
  s.detector.Detect(s.frame, &ours);
  const double g = ours.gain;
  const tp::acq::ChangeDetectorOptions& o = s.detector.options();
  const cv::Mat sq1 = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  const cv::Mat sq2 = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5));
  const cv::Mat sq8 = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(17, 17));
  cv::Mat f, diff, thr, over, raw, a, b, labels, stats, centroids, kept, dilated;
  int regions = 0;
  for (auto _ : state) {
    s.frame.convertTo(f, CV_32FC3);
    cv::absdiff(f, s.mean * g, diff);
    cv::max(s.threshold * g, o.min_abs, thr);
    cv::compare(diff, thr, over, cv::CMP_GT);  // per channel
    cv::Mat ch[3];
    cv::split(over, ch);
    cv::bitwise_or(ch[0], ch[1], raw);
    cv::bitwise_or(raw, ch[2], raw);
    cv::erode(raw, a, sq1, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(255));
    cv::dilate(a, b, sq1, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::dilate(b, a, sq2, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::erode(a, b, sq2, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(255));
    const int n = cv::connectedComponentsWithStats(b, labels, stats, centroids, 8, CV_32S);
    kept = cv::Mat::zeros(b.size(), CV_8UC1);
    for (int y = 0; y < labels.rows; ++y) {
      const int32_t* l = labels.ptr<int32_t>(y);
      uint8_t* k = kept.ptr<uint8_t>(y);
      for (int x = 0; x < labels.cols; ++x)
        k[x] = l[x] > 0 && stats.at<int>(l[x], cv::CC_STAT_AREA) >= o.min_region_area ? 255 : 0;
    }
    (void)n;
    cv::dilate(kept, dilated, sq8, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    regions = cv::connectedComponentsWithStats(dilated, labels, stats, centroids, 8, CV_32S) - 1;
  }
  // Equal terms: the same answer (the benchmark reports any disagreement).
  state.counters["mask_pixels_differing"] = cv::countNonZero(kept != ours.mask);
  state.counters["dilated_pixels_differing"] = cv::countNonZero(dilated != ours.dilated);
  state.counters["regions"] = regions;
}
BENCHMARK(BM_OpenCvChangePeer)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
