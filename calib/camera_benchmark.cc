// Camera-model benchmarks against OpenCV on the same points (Google Benchmark; items = points):
//  - BM_ProjectOurs vs BM_ProjectOpenCv (cv::projectPoints)
//  - BM_UndistortOurs vs BM_UndistortOpenCv (cv::undistortPoints, converged: 200 iterations,
//    eps 1e-16, the setting that matches ours to 1e-9 px) and BM_UndistortOpenCvDefault (5
//    iterations).
#include <benchmark/benchmark.h>

#include <opencv2/calib3d.hpp>
#include <random>
#include <vector>

#include "calib/camera.h"

namespace tp {
namespace {

constexpr int kPoints = 4096;

const PinholeCamera& Camera() {
  static const PinholeCamera cam(640, 480, 620, 618, 321.5, 238.2,
                                 Distortion{-0.12, 0.05, 0.0005, -0.0004, 0.01});
  return cam;
}

std::vector<cv::Point3d> Points() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> xy(-0.45, 0.45), z(0.5, 3.0);
  std::vector<cv::Point3d> p;
  for (int i = 0; i < kPoints; ++i) {
    const double d = z(rng);
    p.emplace_back(xy(rng) * d, xy(rng) * d * 0.75, d);
  }
  return p;
}

std::vector<cv::Point2d> Pixels() {
  std::vector<cv::Point2d> px;
  for (const auto& p : Points()) {
    const Eigen::Vector2d u = Camera().Project(Eigen::Vector3d(p.x, p.y, p.z));
    px.emplace_back(u.x(), u.y());
  }
  return px;
}

cv::Mat K() {
  return (cv::Mat_<double>(3, 3) << Camera().fx(), 0, Camera().cx(), 0, Camera().fy(),
          Camera().cy(), 0, 0, 1);
}
cv::Mat D() {
  const auto d = Camera().distortion();
  return (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
}

void BM_ProjectOurs(benchmark::State& state) {
  const auto pts = Points();
  std::vector<Eigen::Vector2d> out(pts.size());
  for (auto _ : state) {
    for (size_t i = 0; i < pts.size(); ++i)
      out[i] = Camera().Project(Eigen::Vector3d(pts[i].x, pts[i].y, pts[i].z));
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}
BENCHMARK(BM_ProjectOurs);

void BM_ProjectOpenCv(benchmark::State& state) {
  const auto pts = Points();
  std::vector<cv::Point2d> out;
  const cv::Mat rvec = cv::Mat::zeros(3, 1, CV_64F), tvec = cv::Mat::zeros(3, 1, CV_64F), k = K(),
                d = D();
  for (auto _ : state) {
    cv::projectPoints(pts, rvec, tvec, k, d, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}
BENCHMARK(BM_ProjectOpenCv);

void BM_UndistortOurs(benchmark::State& state) {
  const auto px = Pixels();
  std::vector<Eigen::Vector3d> out(px.size());
  for (auto _ : state) {
    for (size_t i = 0; i < px.size(); ++i)
      out[i] = Camera().Unproject(Eigen::Vector2d(px[i].x, px[i].y));
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}
BENCHMARK(BM_UndistortOurs);

void BM_UndistortOpenCv(benchmark::State& state) {
  const auto px = Pixels();
  std::vector<cv::Point2d> out;
  const cv::Mat k = K(), d = D();
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-16);
  for (auto _ : state) {
    cv::undistortPoints(px, out, k, d, cv::noArray(), cv::noArray(), criteria);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}
BENCHMARK(BM_UndistortOpenCv);

void BM_UndistortOpenCvDefault(benchmark::State& state) {
  const auto px = Pixels();
  std::vector<cv::Point2d> out;
  const cv::Mat k = K(), d = D();
  for (auto _ : state) {
    cv::undistortPoints(px, out, k, d);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}
BENCHMARK(BM_UndistortOpenCvDefault);

}  // namespace
}  // namespace tp

BENCHMARK_MAIN();
