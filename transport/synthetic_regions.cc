#include "transport/synthetic_regions.h"

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "core/check.h"

namespace tp::transport {

void SyntheticRegionOptions::Check() const {
  TP_THROW_UNLESS(num_points >= 0,
                  "SyntheticRegionOptions.num_points = " << num_points << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(distance_m) && distance_m > 0,
                  "SyntheticRegionOptions.distance_m = " << distance_m << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(focal_px) && focal_px > 0,
                  "SyntheticRegionOptions.focal_px = " << focal_px << ": must be > 0");
  TP_THROW_UNLESS(std::isfinite(depth_noise_m) && depth_noise_m >= 0,
                  "SyntheticRegionOptions.depth_noise_m = " << depth_noise_m << ": must be >= 0");
  TP_THROW_UNLESS(color_noise >= 0,
                  "SyntheticRegionOptions.color_noise = " << color_noise << ": must be >= 0");
}

acq::PointRegion MakeSyntheticRegion(const std::string& source, uint32_t region_id,
                                     int64_t frame_index, const SyntheticRegionOptions& options) {
  options.Check();
  acq::PointRegion region;
  region.source = source;
  region.region_id = region_id;
  region.frame_index = frame_index;
  region.timestamp_s = static_cast<double>(frame_index) / 30.0;
  region.frame_id = "world";
  const int n = options.num_points;
  region.points.reserve(n);
  region.colors.reserve(n);

  std::mt19937_64 rng(options.seed * 1000003u + region_id * 7919u +
                      static_cast<uint64_t>(frame_index));
  std::normal_distribution<float> depth_noise(0.f, static_cast<float>(options.depth_noise_m));
  std::uniform_int_distribution<int> color_noise(-options.color_noise, options.color_noise);

  // The blob: an ellipse in the image whose area is about n pixels, scanned row by row.
  const double a = std::sqrt(n * 1.6 / M_PI) + 1.0, b = a / 1.6;  // semi-axes (px)
  const double f = options.focal_px;
  const double shift = 2.0 * static_cast<double>(frame_index % 50) + 37.0 * region_id;  // px
  // world_from_cam: the rig looks down at the scene at 30 degrees, offset in x by the region id.
  const Eigen::Matrix3f r_world_from_cam = (Eigen::AngleAxisf(0.35f, Eigen::Vector3f::UnitZ()) *
                                            Eigen::AngleAxisf(-2.1f, Eigen::Vector3f::UnitX()))
                                               .toRotationMatrix();
  const Eigen::Vector3f t_world_from_cam(0.2f * static_cast<float>(region_id % 5), 0.f, 1.8f);
  for (int row = 0; static_cast<int>(region.points.size()) < n; ++row) {
    const double dv = row - b;
    const double half = dv < b ? a * std::sqrt(std::max(0.0, 1.0 - dv * dv / (b * b))) : a;
    const int u0 = static_cast<int>(std::floor(-half)), u1 = static_cast<int>(std::ceil(half));
    for (int u = u0; u <= u1 && static_cast<int>(region.points.size()) < n; ++u) {
      const double x_img = (u + shift) / f, y_img = dv / f;
      // A smooth bump on a plane facing the camera, with a gentle ripple.
      const double r2 = (u * u + dv * dv) / (a * a);
      const double depth = options.distance_m - 0.08 * std::exp(-2.0 * r2) +
                           0.004 * std::sin(0.05 * u) + 0.05 * x_img + depth_noise(rng);
      const Eigen::Vector3f p_in_cam(static_cast<float>(x_img * depth),
                                     static_cast<float>(y_img * depth), static_cast<float>(depth));
      region.points.push_back(r_world_from_cam * p_in_cam + t_world_from_cam);
      const double stripes = 0.5 + 0.5 * std::sin(0.15 * (u + shift) + 0.05 * row);
      const bool check = ((static_cast<int>(std::floor((u + shift) / 24.0)) + row / 24) & 1) != 0;
      const int base[3] = {static_cast<int>(60 + 150 * stripes), check ? 170 : 90,
                           static_cast<int>(200 - 120 * stripes)};
      acq::Rgb8 rgb;
      for (int k = 0; k < 3; ++k)
        rgb[k] = static_cast<uint8_t>(std::clamp(base[k] + color_noise(rng), 0, 255));
      region.colors.push_back(rgb);
    }
  }
  region.UpdateBox();
  return region;
}

}  // namespace tp::transport
