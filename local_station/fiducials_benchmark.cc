// Fiducial detection and tracking benchmarks (Google Benchmark; --benchmark_format=json for JSON),
// on rendered 640x480 head-camera frames of headcam_docking (shadows and sensor noise on):
//  - BM_DetectColorBlobsWholeImage: DetectColorBlobs over the whole frame (what acquisition costs);
//    ...Sequence: the same, cycling over the 20 frames of the tracking sequence.
//  - BM_TrackerProcess: FiducialTracker::Process per frame over a pre-rendered 20-frame stretch,
//    played forwards and backwards so that the tracker keeps tracking (windowed searches).
//  - The peers, the "obvious OpenCV way" on the same frame: colour thresholds with cv::inRange (in
//  HSV
//    after cv::cvtColor, and directly on BGR), cv::findContours and cv::moments for the centroids.
// Everything runs on one core (OpenCV's own threads are switched off), as the 2 ms frame budget of
// detection + tracking + pose is per core.
#include <benchmark/benchmark.h>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/synthetic/renderer.h"
#include "local_station/fiducials.h"

namespace tp::station {
namespace {

constexpr int kFirstFrame = 20;
constexpr int kSequenceFrames = 20;
constexpr int kDetectFrame = 40;

const Scene& Head() {
  static const Scene scene = LoadScene(std::string(TP_SCENES_DIR) + "/headcam_docking.yaml");
  return scene;
}

cv::Mat Render(Renderer& renderer, int frame) {
  renderer.SetTime(Head().TimeOfFrame(frame));
  RenderOutput out;
  renderer.RenderCamera("hmd", frame, RenderOptions{}, &out);
  return out.image;
}

const cv::Mat& DetectFrame() {
  static const cv::Mat image = [] {
    Renderer renderer(Head());
    return Render(renderer, kDetectFrame);
  }();
  return image;
}

// Frames kFirstFrame .. kFirstFrame + 19, then back to kFirstFrame + 1 (a loop without jumps).
const std::vector<cv::Mat>& Sequence() {
  static const std::vector<cv::Mat> frames = [] {
    Renderer renderer(Head());
    std::vector<cv::Mat> v;
    v.reserve(2 * kSequenceFrames);
    for (int i = 0; i < kSequenceFrames; ++i) v.push_back(Render(renderer, kFirstFrame + i));
    for (int i = kSequenceFrames - 2; i >= 1; --i) v.push_back(v[i]);
    return v;
  }();
  return frames;
}

void BM_DetectColorBlobsWholeImage(benchmark::State& state) {
  const cv::Mat& image = DetectFrame();
  FiducialDetections det;
  for (auto _ : state) {
    DetectColorBlobs(image, cv::Rect(), FiducialDetectorOptions{}, &det);
    benchmark::DoNotOptimize(det.green.data());
  }
  state.counters["green"] = static_cast<double>(det.green.size());
  state.counters["red"] = static_cast<double>(det.red.size());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DetectColorBlobsWholeImage)->Unit(benchmark::kMicrosecond);

// The same over the 20 frames of the tracking sequence (the target's size and the table's share
// vary).
void BM_DetectColorBlobsWholeImageSequence(benchmark::State& state) {
  const std::vector<cv::Mat>& frames = Sequence();
  FiducialDetections det;
  size_t i = 0;
  for (auto _ : state) {
    DetectColorBlobs(frames[i], cv::Rect(), FiducialDetectorOptions{}, &det);
    benchmark::DoNotOptimize(det.green.data());
    if (++i == kSequenceFrames) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DetectColorBlobsWholeImageSequence)->Unit(benchmark::kMicrosecond);

void BM_TrackerProcess(benchmark::State& state) {
  const std::vector<cv::Mat>& frames = Sequence();
  TrackerOptions options;
  options.output_filtered = state.range(0) != 0;
  FiducialTracker tracker(options);
  TrackerOutput out;
  size_t i = 0;
  for (auto _ : state) {
    tracker.Process(frames[i], &out);
    benchmark::DoNotOptimize(out.points.data());
    if (++i == frames.size()) i = 0;
  }
  const TrackerStats& s = tracker.stats();
  state.counters["tracked_share"] = static_cast<double>(s.tracked) / static_cast<double>(s.frames);
  state.counters["full_searches"] = static_cast<double>(s.full_searches);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TrackerProcess)->Arg(1)->Unit(benchmark::kMicrosecond);

// The peer: the largest blob's centroid by image moments of its outer contour.
int LargestContourCentroids(const cv::Mat& mask, std::vector<std::vector<cv::Point>>* contours,
                            std::vector<cv::Point2d>* centroids) {
  cv::findContours(mask, *contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  centroids->clear();
  for (const auto& c : *contours) {
    const cv::Moments m = cv::moments(c);
    if (m.m00 >= 4) centroids->emplace_back(m.m10 / m.m00, m.m01 / m.m00);
  }
  return static_cast<int>(centroids->size());
}

void BM_OpenCvHsvInRangeContours(benchmark::State& state) {
  const cv::Mat& image = DetectFrame();
  cv::Mat hsv, green, red_low, red_high, red;
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Point2d> centroids;
  int found = 0;
  for (auto _ : state) {
    cv::cvtColor(image, hsv, cv::COLOR_BGR2HSV);
    cv::inRange(hsv, cv::Scalar(40, 110, 40), cv::Scalar(85, 255, 255), green);
    cv::inRange(hsv, cv::Scalar(0, 110, 40), cv::Scalar(10, 255, 255), red_low);
    cv::inRange(hsv, cv::Scalar(170, 110, 40), cv::Scalar(180, 255, 255), red_high);
    cv::bitwise_or(red_low, red_high, red);
    found = LargestContourCentroids(green, &contours, &centroids);
    found += LargestContourCentroids(red, &contours, &centroids);
    benchmark::DoNotOptimize(centroids.data());
  }
  state.counters["blobs"] = found;
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_OpenCvHsvInRangeContours)->Unit(benchmark::kMicrosecond);

void BM_OpenCvBgrInRangeContours(benchmark::State& state) {
  const cv::Mat& image = DetectFrame();
  cv::Mat green, red;
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Point2d> centroids;
  int found = 0;
  for (auto _ : state) {
    cv::inRange(image, cv::Scalar(0, 60, 0), cv::Scalar(70, 255, 70), green);
    cv::inRange(image, cv::Scalar(0, 0, 60), cv::Scalar(70, 70, 255), red);
    found = LargestContourCentroids(green, &contours, &centroids);
    found += LargestContourCentroids(red, &contours, &centroids);
    benchmark::DoNotOptimize(centroids.data());
  }
  state.counters["blobs"] = found;
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_OpenCvBgrInRangeContours)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace tp::station

int main(int argc, char** argv) {
  cv::setNumThreads(1);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
