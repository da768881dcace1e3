#include "datasets/synthetic/renderer.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>
#include <tuple>

#include "core/check.h"

namespace tp {
namespace {

uint64_t Mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Runs body(r0, r1) over blocks of rows on `threads` threads, handing out blocks dynamically so an
// uneven image (a busy object in one half) still keeps every core busy.
template <typename F>
void ParallelRows(int rows, int threads, const F& body) {
  constexpr int kBlock = 8;
  const int n = std::max(1, std::min(threads, (rows + kBlock - 1) / kBlock));
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int r0 = next.fetch_add(kBlock); r0 < rows; r0 = next.fetch_add(kBlock))
      body(r0, std::min(rows, r0 + kBlock));
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < n; ++i) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
}

// A ray from `o` along `d` (world frame) ready for rtcIntersect1, with no hit recorded yet.
RTCRayHit MakeRayHit(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tnear) {
  RTCRayHit rh;
  rh.ray.org_x = o.x();
  rh.ray.org_y = o.y();
  rh.ray.org_z = o.z();
  rh.ray.dir_x = d.x();
  rh.ray.dir_y = d.y();
  rh.ray.dir_z = d.z();
  rh.ray.tnear = tnear;
  rh.ray.tfar = std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.time = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

struct Hit {
  bool valid = false;
  float depth_param = 0;  // ray parameter (= depth along the optical axis for z = 1 rays)
  int object = -1;
  Eigen::Vector3f color = Eigen::Vector3f::Zero();
};

}  // namespace

struct Renderer::Impl {
  RTCDevice device = nullptr;
  RTCScene rtc = nullptr;
  std::vector<RTCGeometry> geoms;
  std::vector<bool> dynamic;
  // Ray directions (z = 1) per pixel, cached per camera model.
  mutable std::mutex cache_mutex;
  mutable std::map<
      std::tuple<int, int, double, double, double, double, double, double, double, double, double>,
      std::shared_ptr<const std::vector<Eigen::Vector3f>>>
      ray_cache;

  std::shared_ptr<const std::vector<Eigen::Vector3f>> Rays(const PinholeCamera& c) const {
    const auto& d = c.distortion();
    const auto key = std::make_tuple(c.width(), c.height(), c.fx(), c.fy(), c.cx(), c.cy(), d.k1,
                                     d.k2, d.p1, d.p2, d.k3);
    std::lock_guard<std::mutex> lock(cache_mutex);
    auto it = ray_cache.find(key);
    if (it != ray_cache.end()) return it->second;
    auto rays =
        std::make_shared<std::vector<Eigen::Vector3f>>(static_cast<size_t>(c.width()) * c.height());
    for (int v = 0; v < c.height(); ++v)
      for (int u = 0; u < c.width(); ++u)
        (*rays)[static_cast<size_t>(v) * c.width() + u] =
            c.Unproject(Eigen::Vector2d(u, v)).cast<float>();
    ray_cache[key] = rays;
    return rays;
  }
};

Renderer::Renderer(const Scene& scene) : scene_(scene), impl_(std::make_unique<Impl>()) {
  impl_->device = rtcNewDevice("threads=0");
  TP_THROW_UNLESS(impl_->device != nullptr,
                  "Embree: rtcNewDevice failed (error " << rtcGetDeviceError(nullptr) << ")");
  impl_->rtc = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->rtc, RTC_BUILD_QUALITY_MEDIUM);
  for (size_t i = 0; i < scene_.objects.size(); ++i) {
    const SceneObject& obj = scene_.objects[i];
    RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                            obj.mesh.vertices.size());
    auto* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                obj.mesh.triangles.size()));
    for (size_t t = 0; t < obj.mesh.triangles.size(); ++t)
      for (int k = 0; k < 3; ++k) idx[3 * t + k] = static_cast<unsigned>(obj.mesh.triangles[t][k]);
    const bool dyn = scene_.IsDynamic(obj.frame);
    if (dyn) rtcSetGeometryBuildQuality(g, RTC_BUILD_QUALITY_LOW);
    impl_->geoms.push_back(g);
    impl_->dynamic.push_back(dyn);
    rtcAttachGeometryByID(impl_->rtc, g, static_cast<unsigned>(i));
  }
  // Place every object once (static ones stay), then commit.
  time_ = std::numeric_limits<double>::quiet_NaN();
  SetTime(0.0);
}

Renderer::~Renderer() {
  for (RTCGeometry g : impl_->geoms) rtcReleaseGeometry(g);
  if (impl_->rtc) rtcReleaseScene(impl_->rtc);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

void Renderer::SetTime(double t) {
  const bool first = std::isnan(time_);
  for (size_t i = 0; i < scene_.objects.size(); ++i) {
    if (!first && !impl_->dynamic[i]) continue;
    const SceneObject& obj = scene_.objects[i];
    const Rigid3d world_from_frame = scene_.WorldFrom(obj.frame, t);
    const Eigen::Matrix3f R = world_from_frame.RotationMatrix().cast<float>();
    const Eigen::Vector3f tr = world_from_frame.translation.cast<float>();
    auto* v =
        static_cast<float*>(rtcGetGeometryBufferData(impl_->geoms[i], RTC_BUFFER_TYPE_VERTEX, 0));
    for (size_t k = 0; k < obj.mesh.vertices.size(); ++k) {
      const Eigen::Vector3f p = R * obj.mesh.vertices[k] + tr;
      v[3 * k] = p.x();
      v[3 * k + 1] = p.y();
      v[3 * k + 2] = p.z();
    }
    rtcUpdateGeometryBuffer(impl_->geoms[i], RTC_BUFFER_TYPE_VERTEX, 0);
    rtcCommitGeometry(impl_->geoms[i]);
  }
  rtcCommitScene(impl_->rtc);
  const RTCError err = rtcGetDeviceError(impl_->device);
  TP_CHECK(err == RTC_ERROR_NONE);
  time_ = t;
}

double Renderer::CastRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                         int* object_id) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh = MakeRayHit(origin.cast<float>(), direction.cast<float>(), 0.0f);
  rtcIntersect1(impl_->rtc, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
    if (object_id) *object_id = 0;
    return std::numeric_limits<double>::infinity();
  }
  if (object_id) *object_id = scene_.objects[rh.hit.geomID].id;
  return rh.ray.tfar;
}

void Renderer::RenderCamera(const std::string& camera_name, int64_t frame_index,
                            const RenderOptions& options, RenderOutput* out) const {
  const SceneCamera& cam = scene_.camera(camera_name);
  size_t cam_index = 0;
  while (scene_.cameras[cam_index].name != camera_name) ++cam_index;
  const uint64_t key = Mix64(static_cast<uint64_t>(frame_index) * 1315423911ull + cam_index);
  Render(cam.camera, scene_.WorldFrom(camera_name, time_),
         options.antialias > 0 ? options.antialias : cam.antialias, options, key, out);
}

void RenderOptions::Check() const {
  // <= 0 selects the scene camera's setting; an override obeys the scene files' range 1..8.
  TP_THROW_UNLESS(antialias <= 8, "RenderOptions.antialias = "
                                      << antialias << ": must be <= 8 (<= 0 = the camera's)");
}

void Renderer::Render(const PinholeCamera& camera, const Rigid3d& world_from_cam, int antialias,
                      const RenderOptions& options, uint64_t noise_key, RenderOutput* out) const {
  options.Check();
  const int W = camera.width(), H = camera.height();
  const int threads = options.threads > 0
                          ? options.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const auto rays = impl_->Rays(camera);
  const Eigen::Matrix3f R = world_from_cam.RotationMatrix().cast<float>();
  const Eigen::Vector3f C = world_from_cam.translation.cast<float>();
  const Eigen::Vector3f L = scene_.light.direction_to_light.cast<float>();
  const bool shadows = options.shadows && scene_.light.shadows;
  RTCScene rtc = impl_->rtc;
  const auto& objects = scene_.objects;
  const float ambient = scene_.light.ambient, diffuse = scene_.light.diffuse;
  const Eigen::Vector3f background = scene_.background;

  std::vector<int64_t> ray_counts(static_cast<size_t>(H), 0);
  auto trace = [&](const Eigen::Vector3f& dir_cam, int64_t* counter) {
    Hit hit;
    const Eigen::Vector3f d = R * dir_cam;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh = MakeRayHit(C, d, 1e-4f);
    rtcIntersect1(rtc, &ctx, &rh);
    ++*counter;
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
      hit.color = background;
      return hit;
    }
    const SceneObject& obj = objects[rh.hit.geomID];
    const Eigen::Vector3i& tri = obj.mesh.triangles[rh.hit.primID];
    const float bu = rh.hit.u, bv = rh.hit.v;
    const Eigen::Vector2f uv =
        (1 - bu - bv) * obj.mesh.uv[tri[0]] + bu * obj.mesh.uv[tri[1]] + bv * obj.mesh.uv[tri[2]];
    Eigen::Vector3f n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
    n.normalize();
    if (n.dot(d) > 0) n = -n;
    float light = ambient;
    const float lambert = n.dot(L);
    if (lambert > 0) {
      bool lit = true;
      if (shadows) {
        const Eigen::Vector3f p = C + rh.ray.tfar * d + 1e-4f * n;
        RTCRay sr;
        sr.org_x = p.x();
        sr.org_y = p.y();
        sr.org_z = p.z();
        sr.dir_x = L.x();
        sr.dir_y = L.y();
        sr.dir_z = L.z();
        sr.tnear = 0;
        sr.tfar = std::numeric_limits<float>::infinity();
        sr.mask = 0xFFFFFFFFu;
        sr.time = 0;
        sr.flags = 0;
        RTCIntersectContext sctx;
        rtcInitIntersectContext(&sctx);
        rtcOccluded1(rtc, &sctx, &sr);
        ++*counter;
        lit = sr.tfar >= 0;
      }
      if (lit) light += diffuse * lambert;
    }
    hit.valid = true;
    hit.depth_param = rh.ray.tfar;
    hit.object = static_cast<int>(rh.hit.geomID);
    hit.color = obj.texture.Evaluate(uv.x(), uv.y()) * light;
    return hit;
  };

  cv::Mat color(H, W, CV_32FC3);
  out->depth.create(H, W, CV_32FC1);
  out->mask.create(H, W, CV_8UC1);
  std::vector<int> object_of(static_cast<size_t>(W) * H, -1);

  // Pass 1: one ray through each pixel centre.
  ParallelRows(H, threads, [&](int r0, int r1) {
    for (int v = r0; v < r1; ++v) {
      auto* c = color.ptr<cv::Vec3f>(v);
      auto* dep = out->depth.ptr<float>(v);
      auto* msk = out->mask.ptr<uint8_t>(v);
      for (int u = 0; u < W; ++u) {
        const Hit h = trace((*rays)[static_cast<size_t>(v) * W + u], &ray_counts[v]);
        c[u] = cv::Vec3f(h.color.x(), h.color.y(), h.color.z());
        dep[u] = h.valid ? h.depth_param : 0.0f;
        msk[u] = h.valid ? static_cast<uint8_t>(objects[h.object].id) : 0;
        object_of[static_cast<size_t>(v) * W + u] = h.object;
      }
    }
  });

  // Pass 2: supersample pixels on object edges and depth discontinuities.
  if (antialias > 1) {
    auto is_edge = [&](int u, int v) {
      const int o = object_of[static_cast<size_t>(v) * W + u];
      const float d = out->depth.at<float>(v, u);
      const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
      for (int k = 0; k < 4; ++k) {
        const int uu = u + du[k], vv = v + dv[k];
        if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
        if (object_of[static_cast<size_t>(vv) * W + uu] != o) return true;
        if (std::fabs(out->depth.at<float>(vv, uu) - d) > 0.02f * d) return true;
      }
      return false;
    };
    const int n = antialias;
    ParallelRows(H, threads, [&](int r0, int r1) {
      for (int v = r0; v < r1; ++v) {
        for (int u = 0; u < W; ++u) {
          if (!is_edge(u, v)) continue;
          Eigen::Vector3f sum = Eigen::Vector3f::Zero();
          for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
              const Eigen::Vector2d px(u - 0.5 + (i + 0.5) / n, v - 0.5 + (j + 0.5) / n);
              sum += trace(camera.Unproject(px).cast<float>(), &ray_counts[v]).color;
            }
          sum /= static_cast<float>(n * n);
          color.at<cv::Vec3f>(v, u) = cv::Vec3f(sum.x(), sum.y(), sum.z());
        }
      }
    });
  }

  if (options.sensor_effects && scene_.noise.blur_sigma > 0)
    cv::GaussianBlur(color, color, cv::Size(0, 0), scene_.noise.blur_sigma, scene_.noise.blur_sigma,
                     cv::BORDER_REFLECT);
  // Noise (one counter-based stream per row, so the result does not depend on the thread count),
  // RGB -> BGR and 8-bit quantisation in one parallel pass.
  const bool noisy = options.sensor_effects && scene_.noise.sigma > 0;
  const uint64_t noise_seed = Mix64(noise_key ^ (static_cast<uint64_t>(scene_.seed) << 32));
  const float sigma = static_cast<float>(scene_.noise.sigma / 255.0);
  out->image.create(H, W, CV_8UC3);
  ParallelRows(H, threads, [&](int r0, int r1) {
    cv::Mat noise_row(1, W, CV_32FC3, cv::Scalar::all(0));
    for (int v = r0; v < r1; ++v) {
      if (noisy) {
        cv::RNG rng(Mix64(noise_seed + static_cast<uint64_t>(v)));
        rng.fill(noise_row, cv::RNG::NORMAL, 0.0, sigma);
      }
      const auto* c = color.ptr<cv::Vec3f>(v);
      const auto* n = noise_row.ptr<cv::Vec3f>(0);
      auto* o = out->image.ptr<cv::Vec3b>(v);
      for (int u = 0; u < W; ++u) {
        for (int k = 0; k < 3; ++k)
          o[u][2 - k] = cv::saturate_cast<uint8_t>((c[u][k] + n[u][k]) * 255.0f);
      }
    }
  });
  out->rays = 0;
  for (int64_t c : ray_counts) out->rays += c;
}

WorldTriangles PlaceTriangles(const Scene& scene, double t) {
  WorldTriangles out;
  for (const SceneObject& obj : scene.objects) {
    const Rigid3d world_from_frame = scene.WorldFrom(obj.frame, t);
    for (const Eigen::Vector3i& tri : obj.mesh.triangles) {
      // Vertices go through float like the Embree path, so both see the same triangles.
      Eigen::Vector3d p[3];
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3f v =
            world_from_frame.RotationMatrix().cast<float>() * obj.mesh.vertices[tri[k]] +
            world_from_frame.translation.cast<float>();
        p[k] = v.cast<double>();
      }
      out.v0.push_back(p[0]);
      out.e1.push_back(p[1] - p[0]);
      out.e2.push_back(p[2] - p[0]);
      out.object_id.push_back(obj.id);
    }
  }
  return out;
}

double BruteForceCastRay(const WorldTriangles& tris, const Eigen::Vector3d& origin,
                         const Eigen::Vector3d& direction, int* object_id) {
  double best = std::numeric_limits<double>::infinity();
  int best_id = 0;
  for (size_t i = 0; i < tris.v0.size(); ++i) {
    // Moller-Trumbore.
    const Eigen::Vector3d p = direction.cross(tris.e2[i]);
    const double det = tris.e1[i].dot(p);
    if (std::fabs(det) < 1e-15) continue;
    const double inv = 1.0 / det;
    const Eigen::Vector3d s = origin - tris.v0[i];
    const double u = s.dot(p) * inv;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(tris.e1[i]);
    const double v = direction.dot(q) * inv;
    if (v < 0 || u + v > 1) continue;
    const double t = tris.e2[i].dot(q) * inv;
    if (t > 0 && t < best) {
      best = t;
      best_id = tris.object_id[i];
    }
  }
  if (object_id) *object_id = best_id;
  return best;
}

double BruteForceCastRay(const Scene& scene, double t, const Eigen::Vector3d& origin,
                         const Eigen::Vector3d& direction, int* object_id) {
  return BruteForceCastRay(PlaceTriangles(scene, t), origin, direction, object_id);
}

}  // namespace tp
