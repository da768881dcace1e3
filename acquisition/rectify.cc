#include "acquisition/rectify.h"

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "acquisition/stereo_matcher.h"
#include "core/check.h"

namespace tp::acq {

void RectifyOptions::Check() const {
  TP_THROW_UNLESS(width >= 0,
                  "RectifyOptions.width = " << width << ": must be >= 0 (0 = the reference's)");
  TP_THROW_UNLESS(height >= 0,
                  "RectifyOptions.height = " << height << ": must be >= 0 (0 = the reference's)");
  TP_THROW_UNLESS(std::isfinite(focal_scale) && focal_scale > 0,
                  "RectifyOptions.focal_scale = " << focal_scale << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(max_tilt_deg) && max_tilt_deg > 0,
                  "RectifyOptions.max_tilt_deg = " << max_tilt_deg << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(min_baseline_m) && min_baseline_m > 0,
                  "RectifyOptions.min_baseline_m = " << min_baseline_m << ": must be > 0");
  // The affine pinhole is used while fy / fx lies in [1 / max_aspect, max_aspect].
  TP_THROW_UNLESS(std::isfinite(max_aspect) && max_aspect >= 1,
                  "RectifyOptions.max_aspect = " << max_aspect << ": must be >= 1");
}

namespace {

constexpr double kPi = 3.14159265358979323846;

// Builds the float maps of one camera into the rectified frame, and its valid mask.
void BuildMaps(const RectifiedTriple& r, const RigCamera& cam, cv::Mat* map_x, cv::Mat* map_y,
               cv::Mat* valid) {
  map_x->create(r.height, r.width, CV_32FC1);
  map_y->create(r.height, r.width, CV_32FC1);
  valid->create(r.height, r.width, CV_8UC1);
  const Eigen::Matrix3d cam_from_rect =
      cam.world_from_cam.RotationMatrix().transpose() * r.world_from_rect;
  for (int v = 0; v < r.height; ++v) {
    float* mx = map_x->ptr<float>(v);
    float* my = map_y->ptr<float>(v);
    uint8_t* ok = valid->ptr<uint8_t>(v);
    for (int u = 0; u < r.width; ++u) {
      const Eigen::Vector3d ray = cam_from_rect * r.RayOf(u, v);
      Eigen::Vector2d px;
      if (cam.camera.ProjectChecked(ray, &px, 1e-6) && cam.camera.InImage(px)) {
        mx[u] = static_cast<float>(px.x());
        my[u] = static_cast<float>(px.y());
        ok[u] = 255;
      } else {
        mx[u] = my[u] = -10.f;  // outside: remap's constant border
        ok[u] = 0;
      }
    }
  }
}

RectifiedTriple Rectify(const Rig& rig, const std::string& name, const CameraId ids[3],
                        int num_partners, const RectifyOptions& o) {
  o.Check();
  RectifiedTriple r;
  r.name = name;
  r.num_partners = num_partners;
  const int n = num_partners + 1;
  for (int k = 0; k < 3; ++k) r.cameras[k] = k < n ? ids[k] : CameraId{};
  for (int k = 0; k < n; ++k) {
    TP_THROW_UNLESS(ids[k].value >= 0 && ids[k].value < rig.num_cameras(),
                    "triple " << name << ": camera index " << ids[k].value << " is not in the rig");
    r.camera_names[k] = rig.camera(ids[k]).name;
    r.source_size[k] =
        cv::Size(rig.camera(ids[k]).camera.width(), rig.camera(ids[k]).camera.height());
  }
  const RigCamera& ref = rig.camera(ids[0]);
  const Eigen::Vector3d c0 = ref.center_in_world();
  Eigen::Vector3d b[2];
  for (int k = 0; k < num_partners; ++k) {
    b[k] = rig.camera(ids[k + 1]).center_in_world() - c0;
    TP_THROW_UNLESS(b[k].norm() >= o.min_baseline_m,
                    "triple " << name << ": degenerate baseline " << b[k].norm() << " m between "
                              << ref.name << " and " << r.camera_names[k + 1]);
  }
  const Eigen::Vector3d x = b[0].normalized();
  const Eigen::Vector3d ref_axis = ref.world_from_cam.RotationMatrix().col(2);
  Eigen::Vector3d z;
  bool collinear = num_partners == 1;
  if (num_partners == 2) {
    const Eigen::Vector3d nrm = b[0].cross(b[1]);
    const double sin_angle = nrm.norm() / (b[0].norm() * b[1].norm());
    collinear = sin_angle < std::sin(2.0 * kPi / 180.0);
    if (!collinear) z = nrm.normalized();
  }
  if (collinear) {
    Eigen::Vector3d mean_axis = Eigen::Vector3d::Zero();
    for (int k = 0; k < n; ++k)
      mean_axis += rig.camera(ids[k]).world_from_cam.RotationMatrix().col(2);
    z = mean_axis - mean_axis.dot(x) * x;
    TP_THROW_UNLESS(z.norm() > 0.2 * n, "triple " << name << ": degenerate baseline: " << ref.name
                                                  << " -> " << r.camera_names[1]
                                                  << " points along the viewing direction");
    z.normalize();
  }
  if (z.dot(ref_axis) < 0) z = -z;
  for (int k = 0; k < n; ++k) {
    const RigCamera& c = rig.camera(ids[k]);
    const double tilt =
        std::acos(std::min(1.0, z.dot(c.world_from_cam.RotationMatrix().col(2)))) * 180 / kPi;
    TP_THROW_UNLESS(tilt <= o.max_tilt_deg,
                    "triple " << name << ": camera " << c.name << " looks " << tilt
                              << " deg away from the rectified axis (max " << o.max_tilt_deg
                              << "): the plane of the camera centres is too oblique to the view");
  }
  const Eigen::Vector3d y = z.cross(x);
  r.world_from_rect.col(0) = x;
  r.world_from_rect.col(1) = y;
  r.world_from_rect.col(2) = z;
  r.ref_center = c0;
  r.baseline0 = b[0].norm();
  for (int k = 0; k < num_partners; ++k) {
    const Eigen::Vector3d bk = r.world_from_rect.transpose() * b[k];
    r.shift[k] = Eigen::Vector2d(bk.x(), bk.y()) / r.baseline0;
  }
  r.shift[0] = Eigen::Vector2d(1, 0);  // exact by construction
  r.fx = 0.5 * (ref.camera.fx() + ref.camera.fy()) * o.focal_scale *
         (static_cast<double>(o.width > 0 ? o.width : ref.camera.width()) / ref.camera.width());
  r.fy = r.fx;
  r.skew = 0;
  if (o.integer_shift && num_partners == 2 && !collinear) {
    const Eigen::Vector3d b1 = r.world_from_rect.transpose() * b[1];
    const double aspect = r.baseline0 / std::abs(b1.y());
    if (std::abs(b1.y()) > 1e-9 && aspect <= o.max_aspect && aspect >= 1.0 / o.max_aspect) {
      r.fy = r.fx * aspect;
      r.skew = -r.fx * b1.x() / b1.y();
      r.shift[1] = Eigen::Vector2d(0, b1.y() > 0 ? 1.0 : -1.0);
    }
  }
  r.width = o.width > 0 ? o.width : ref.camera.width();
  r.height =
      o.height > 0 ? o.height : static_cast<int>(std::lround(ref.camera.height() * r.fy / r.fx));
  // Principal point: centre the reference image's undistorted footprint in the rectified image.
  const Eigen::Matrix3d rect_from_cam =
      r.world_from_rect.transpose() * ref.world_from_cam.RotationMatrix();
  Eigen::Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
  const int W = ref.camera.width(), H = ref.camera.height();
  for (int i = 0; i <= 16; ++i) {
    const double t = i / 16.0;
    for (const Eigen::Vector2d& px :
         {Eigen::Vector2d(t * (W - 1), 0), Eigen::Vector2d(t * (W - 1), H - 1),
          Eigen::Vector2d(0, t * (H - 1)), Eigen::Vector2d(W - 1, t * (H - 1))}) {
      const Eigen::Vector3d ray = rect_from_cam * ref.camera.Unproject(px);
      TP_THROW_UNLESS(ray.z() > 1e-3, "triple " << name << ": camera " << ref.name
                                                << " sees behind the rectified plane");
      const Eigen::Vector2d q((r.fx * ray.x() + r.skew * ray.y()) / ray.z(),
                              r.fy * ray.y() / ray.z());
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
  }
  r.cx = 0.5 * (r.width - 1) - 0.5 * (lo.x() + hi.x());
  r.cy = 0.5 * (r.height - 1) - 0.5 * (lo.y() + hi.y());
  for (int k = 0; k < n; ++k) {
    cv::Mat mx, my;
    BuildMaps(r, rig.camera(ids[k]), &mx, &my, &r.valid[k]);
    if (k == 0) {
      r.ref_map_x = mx;
      r.ref_map_y = my;
    }
    cv::convertMaps(mx, my, r.map1[k], r.map2[k], CV_16SC2);
  }
  return r;
}

}  // namespace

Eigen::Vector3d RectifiedTriple::WorldPoint(double u, double v, double d) const {
  return ref_center + world_from_rect * (RayOf(u, v) * DepthFromDisparity(d));
}

bool RectifiedTriple::ProjectWorld(const Eigen::Vector3d& p_world, Eigen::Vector2d* pixel,
                                   double* disparity) const {
  const Eigen::Vector3d p = world_from_rect.transpose() * (p_world - ref_center);
  if (p.z() <= 1e-9) return false;
  *pixel = PixelOf(p);
  *disparity = DisparityFromDepth(p.z());
  return true;
}

RectifiedTriple RectifyTriple(const Rig& rig, const Triple& triple, const RectifyOptions& options) {
  const CameraId ids[3] = {triple.reference, triple.partners[0], triple.partners[1]};
  const int num_partners = triple.partners[1].value >= 0 ? 2 : 1;
  return Rectify(rig, triple.name, ids, num_partners, options);
}

RectifiedTriple RectifyPair(const Rig& rig, const std::string& reference,
                            const std::string& partner, const RectifyOptions& options) {
  const CameraId ids[3] = {rig.FindCamera(reference, "rectification pair"),
                           rig.FindCamera(partner, "rectification pair"), CameraId{}};
  return Rectify(rig, reference + "+" + partner, ids, 1, options);
}

void RectifyImage(const RectifiedTriple& rect, int k, const cv::Mat& image, cv::Mat* out) {
  TP_THROW_UNLESS(k >= 0 && k <= rect.num_partners, "triple " << rect.name << ": no image " << k);
  TP_THROW_UNLESS(!image.empty(),
                  "triple " << rect.name << ": camera " << rect.camera_names[k] << ": empty image");
  TP_THROW_UNLESS(image.size() == rect.source_size[k],
                  "triple " << rect.name << ": camera " << rect.camera_names[k] << ": image is "
                            << image.cols << "x" << image.rows << ", the rig says "
                            << rect.source_size[k].width << "x" << rect.source_size[k].height);
  TP_THROW_UNLESS(image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3),
                  "triple " << rect.name << ": camera " << rect.camera_names[k]
                            << ": image must be 8-bit grey or BGR");
  cv::remap(image, *out, rect.map1[k], rect.map2[k], cv::INTER_LINEAR, cv::BORDER_CONSTANT);
}

void RectifyReferenceMask(const RectifiedTriple& rect, const cv::Mat& mask, cv::Mat* out) {
  TP_THROW_UNLESS(mask.type() == CV_8UC1 && mask.size() == rect.source_size[0],
                  "triple " << rect.name << ": camera " << rect.camera_names[0]
                            << ": mask must be 8-bit single channel of the camera's size");
  cv::remap(mask, *out, rect.ref_map_x, rect.ref_map_y, cv::INTER_NEAREST, cv::BORDER_CONSTANT);
}

}  // namespace tp::acq
