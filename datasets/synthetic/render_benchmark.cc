// Rendering benchmarks (Google Benchmark; --benchmark_format=json for JSON):
//  - BM_RenderRigSevenViews: the seven 640x480 views of the docking scene at one instant.
//  - BM_RenderHeadCamera: one head-camera frame (640x480, edge anti-aliasing 3x3).
//  - BM_EmbreeRays vs BM_BruteForceRays: the same primary rays through Embree's BVH and through the
//    Moller-Trumbore reference over every triangle (the peer), as items (rays) per second.
#include <benchmark/benchmark.h>

#include <random>

#include "datasets/synthetic/renderer.h"

namespace tp {
namespace {

const Scene& Remote() {
  static const Scene scene = LoadScene(std::string(TP_SCENES_DIR) + "/docking_remote.yaml");
  return scene;
}
const Scene& Head() {
  static const Scene scene = LoadScene(std::string(TP_SCENES_DIR) + "/headcam_docking.yaml");
  return scene;
}

void BM_RenderRigSevenViews(benchmark::State& state) {
  Renderer renderer(Remote());
  renderer.SetTime(1.5);
  RenderOptions opts;
  opts.threads = static_cast<int>(state.range(0));
  RenderOutput out;
  int64_t rays = 0;
  for (auto _ : state) {
    for (const SceneCamera& c : Remote().cameras) {
      renderer.RenderCamera(c.name, 15, opts, &out);
      rays += out.rays;
    }
    benchmark::DoNotOptimize(out.image.data);
  }
  state.counters["rays_per_s"] =
      benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderRigSevenViews)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RenderHeadCamera(benchmark::State& state) {
  Renderer renderer(Head());
  renderer.SetTime(2.0);
  RenderOptions opts;
  opts.threads = static_cast<int>(state.range(0));
  RenderOutput out;
  for (auto _ : state) {
    renderer.RenderCamera("hmd", 40, opts, &out);
    benchmark::DoNotOptimize(out.image.data);
  }
}
BENCHMARK(BM_RenderHeadCamera)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> CameraRays(int n) {
  const Scene& s = Remote();
  const Rig rig = s.MakeRig();
  const RigCamera& cam = rig.cameras()[0];
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 639), v(0, 479);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> rays;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d d =
        cam.world_from_cam.rotation * cam.camera.Unproject(Eigen::Vector2d(u(rng), v(rng)));
    rays.emplace_back(cam.world_from_cam.translation, d);
  }
  return rays;
}

void BM_EmbreeRays(benchmark::State& state) {
  Renderer renderer(Remote());
  const auto rays = CameraRays(2048);
  for (auto _ : state) {
    double sum = 0;
    int id = 0;
    for (const auto& r : rays) sum += renderer.CastRay(r.first, r.second, &id);
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(rays.size()));
}
BENCHMARK(BM_EmbreeRays)->Unit(benchmark::kMicrosecond);

void BM_BruteForceRays(benchmark::State& state) {
  const WorldTriangles tris = PlaceTriangles(Remote(), 0.0);
  const auto rays = CameraRays(2048);
  for (auto _ : state) {
    double sum = 0;
    int id = 0;
    for (const auto& r : rays) sum += BruteForceCastRay(tris, r.first, r.second, &id);
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(rays.size()));
  state.counters["triangles"] = static_cast<double>(tris.v0.size());
}
BENCHMARK(BM_BruteForceRays)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace tp

BENCHMARK_MAIN();
