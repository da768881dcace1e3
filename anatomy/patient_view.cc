#include "anatomy/patient_view.h"

#include <embree3/rtcore.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "core/check.h"

namespace tp {

std::vector<Eigen::Vector3d> RemoteRigCameraEyes() {
  return {{-0.2672, -0.9136, 1.10}, {-0.2672, -0.9136, 1.25}, {-0.0906, -0.9459, 1.10},
          {-0.0906, -0.9459, 1.25}, {0.0906, -0.9459, 1.10},  {0.0906, -0.9459, 1.25},
          {0.2672, -0.9136, 1.10}};
}

struct MeshRayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  SurfaceMesh mesh;  // for the outward normals, from the winding
};

MeshRayCaster::MeshRayCaster(const SurfaceMesh& mesh) : impl_(std::make_unique<Impl>()) {
  TP_THROW_UNLESS(!mesh.triangles.empty(), "MeshRayCaster: the mesh has no triangles");
  const int n = static_cast<int>(mesh.vertices.size());
  for (const auto& t : mesh.triangles) {
    TP_THROW_UNLESS(t.minCoeff() >= 0 && t.maxCoeff() < n,
                    "MeshRayCaster: triangle index " << t.transpose() << " outside 0.." << n - 1);
  }
  impl_->mesh = mesh;
  impl_->device = rtcNewDevice("threads=1");
  TP_CHECK(impl_->device != nullptr);
  impl_->scene = rtcNewScene(impl_->device);
  RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                        RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                        mesh.vertices.size()));
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    for (int a = 0; a < 3; ++a) v[3 * i + a] = static_cast<float>(mesh.vertices[i][a]);
  }
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0,
                                                             RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                             mesh.triangles.size()));
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int a = 0; a < 3; ++a) idx[3 * i + a] = static_cast<unsigned>(mesh.triangles[i][a]);
  }
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(impl_->scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(impl_->scene);
}

MeshRayCaster::~MeshRayCaster() {
  if (impl_->scene != nullptr) rtcReleaseScene(impl_->scene);
  if (impl_->device != nullptr) rtcReleaseDevice(impl_->device);
}

bool MeshRayCaster::Cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double* t,
                         Eigen::Vector3d* unit_normal, double t_min, double t_max) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh{};
  rh.ray.org_x = static_cast<float>(origin.x());
  rh.ray.org_y = static_cast<float>(origin.y());
  rh.ray.org_z = static_cast<float>(origin.z());
  rh.ray.dir_x = static_cast<float>(direction.x());
  rh.ray.dir_y = static_cast<float>(direction.y());
  rh.ray.dir_z = static_cast<float>(direction.z());
  rh.ray.tnear = static_cast<float>(t_min);
  rh.ray.tfar =
      std::isinf(t_max) ? std::numeric_limits<float>::infinity() : static_cast<float>(t_max);
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  *t = rh.ray.tfar;
  // The outward normal of the counter-clockwise winding (not Embree's Ng, whose sign convention
  // differs).
  const Eigen::Vector3i& tri = impl_->mesh.triangles[rh.hit.primID];
  const auto& p = impl_->mesh.vertices;
  *unit_normal = (p[tri[1]] - p[tri[0]]).cross(p[tri[2]] - p[tri[0]]).normalized();
  return true;
}

void RigViewOptions::Check() const {
  TP_THROW_UNLESS(!camera_eyes.empty(), "RigViewOptions: camera_eyes is empty");
  TP_THROW_UNLESS(focal_px > 0, "RigViewOptions: focal_px " << focal_px << " must be > 0");
  TP_THROW_UNLESS(pixel_stride >= 1, "RigViewOptions: pixel_stride " << pixel_stride << " < 1");
  TP_THROW_UNLESS(range_sigma_m >= 0, "RigViewOptions: range_sigma_m " << range_sigma_m << " < 0");
  TP_THROW_UNLESS(max_incidence_deg > 0 && max_incidence_deg <= 90,
                  "RigViewOptions: max_incidence_deg " << max_incidence_deg << " outside (0, 90]");
  TP_THROW_UNLESS(outlier_fraction >= 0 && outlier_fraction < 1,
                  "RigViewOptions: outlier_fraction " << outlier_fraction << " outside [0, 1)");
  TP_THROW_UNLESS(outlier_margin_m >= 0,
                  "RigViewOptions: outlier_margin_m " << outlier_margin_m << " < 0");
}

std::vector<Eigen::Vector3d> ViewFromRig(const SurfaceMesh& mesh_in_world,
                                         const RigViewOptions& options, RigViewReport* report) {
  options.Check();
  const MeshRayCaster caster(mesh_in_world);
  const Eigen::Vector3d lo = mesh_in_world.BoundsMin(), hi = mesh_in_world.BoundsMax();
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const double radius = 0.5 * (hi - lo).norm();
  const double cos_max = std::cos(options.max_incidence_deg * M_PI / 180);
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> noise(0.0, options.range_sigma_m);
  std::vector<Eigen::Vector3d> points;
  RigViewReport rep;
  for (const Eigen::Vector3d& eye : options.camera_eyes) {
    const Eigen::Vector3d forward = (centre - eye).normalized();
    // Any image axes: right is horizontal (world z up), down completes the frame.
    Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ());
    if (right.norm() < 1e-6) right = Eigen::Vector3d::UnitX();
    right.normalize();
    const Eigen::Vector3d down = forward.cross(right);
    const double distance = (centre - eye).norm();
    const double half_angle = std::asin(std::min(1.0, radius / distance));
    const int half_px = static_cast<int>(std::ceil(std::tan(half_angle) * options.focal_px));
    int seen = 0;
    for (int v = -half_px; v <= half_px; v += options.pixel_stride) {
      for (int u = -half_px; u <= half_px; u += options.pixel_stride) {
        const Eigen::Vector3d dir =
            (forward + (u / options.focal_px) * right + (v / options.focal_px) * down).normalized();
        double t = 0;
        Eigen::Vector3d n;
        if (!caster.Cast(eye, dir, &t, &n)) continue;
        if (-n.dot(dir) < cos_max) continue;  // back-facing or grazing
        points.push_back(eye + (t + noise(rng)) * dir);
        ++seen;
      }
    }
    rep.points_per_camera.push_back(seen);
  }
  const int n_outliers = static_cast<int>(std::round(options.outlier_fraction * points.size()));
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(options.outlier_margin_m);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < n_outliers; ++i) {
    const Eigen::Vector3d r(unit(rng), unit(rng), unit(rng));
    points.push_back((lo - margin) + r.cwiseProduct(hi - lo + 2 * margin));
  }
  rep.outliers = n_outliers;
  if (report != nullptr) *report = rep;
  return points;
}

}  // namespace tp
