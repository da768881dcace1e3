// Embree ray tracer of the synthetic world: colour image, metric depth and object masks per camera.
//
// Per pixel, one primary ray through the pixel centre (after removing lens distortion with the
// camera model, so rendered images carry the camera's true distortion) gives depth along the
// optical axis and the object id; shading is Lambertian with ambient light and an optional hard
// shadow from a directional light. Pixels on object edges (a 4-neighbour sees another object) are
// re-rendered with n x n stratified samples (edge-adaptive anti-aliasing). Sensor effects follow:
// Gaussian blur, then additive Gaussian noise from a counter-based seed, then 8-bit quantisation.
// Output is a pure function of (scene, time, camera, seed): renders are bit-identical across runs
// and thread counts.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "datasets/synthetic/scene.h"

namespace tp {

struct RenderOptions {
  bool shadows = true;         // and the scene's light enables them
  bool sensor_effects = true;  // blur and noise from the scene's SensorNoise
  int antialias = -1;          // n x n edge samples; -1 = the scene camera's setting
  int threads = 0;             // 0 = hardware concurrency
  void Check() const;          // throws tp::InputError naming the field
};

struct RenderOutput {
  cv::Mat image;     // CV_8UC3 BGR
  cv::Mat depth;     // CV_32FC1 metres along the optical axis, 0 where no surface
  cv::Mat mask;      // CV_8UC1 object id, 0 where no surface
  int64_t rays = 0;  // rays traced (primary + shadow), for benchmarks
};

struct RenderStats {
  int64_t rays = 0;
};

class Renderer {
 public:
  // Builds the Embree scene. Throws InputError if Embree cannot start.
  explicit Renderer(const Scene& scene);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  const Scene& scene() const { return scene_; }

  // Moves the dynamic objects to time t (seconds) and rebuilds what changed.
  void SetTime(double t);
  double time() const { return time_; }

  // Renders from an arbitrary camera pose. `noise_key` selects the noise realisation (use a frame
  // and camera dependent value); outputs are (re)allocated to the camera's size.
  void Render(const PinholeCamera& camera, const Rigid3d& world_from_cam, int antialias,
              const RenderOptions& options, uint64_t noise_key, RenderOutput* out) const;

  // Renders scene camera `camera_name` at the current time.
  void RenderCamera(const std::string& camera_name, int64_t frame_index,
                    const RenderOptions& options, RenderOutput* out) const;

  // Casts one ray (world frame) and returns the hit distance along `direction` (in units of its
  // length) or +inf; `object_id` gets the id hit (0 if none). For tests.
  double CastRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                 int* object_id) const;

 private:
  struct Impl;
  const Scene& scene_;
  std::unique_ptr<Impl> impl_;
  double time_ = 0;
};

// Reference ray cast without Embree: Moller-Trumbore against every triangle of every object placed
// at time t (double precision). O(triangles) per ray; the peer that tests and benchmarks compare
// the Embree path against. Returns the hit distance in units of |direction| or +inf.
double BruteForceCastRay(const Scene& scene, double t, const Eigen::Vector3d& origin,
                         const Eigen::Vector3d& direction, int* object_id);

// The world-frame triangles of the scene at time t, for BruteForceCastRay's callers that cast many
// rays.
struct WorldTriangles {
  std::vector<Eigen::Vector3d> v0, e1, e2;  // vertex 0 and the two edges
  std::vector<int> object_id;
};
WorldTriangles PlaceTriangles(const Scene& scene, double t);
double BruteForceCastRay(const WorldTriangles& tris, const Eigen::Vector3d& origin,
                         const Eigen::Vector3d& direction, int* object_id);

}  // namespace tp
