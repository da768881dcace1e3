// The matcher's input checks, in a file of their own: stereo_matcher.cc is compiled with
// -ffinite-math-only, under which std::isfinite folds to true and NaN inputs would pass.
#include <cmath>

#include "acquisition/stereo_matcher.h"
#include "core/check.h"

namespace tp::acq {

void StereoOptions::Check() const {
  TP_THROW_UNLESS(window >= 3 && window <= 31 && window % 2 == 1,
                  "StereoOptions.window = " << window << ": must be odd in 3..31");
  TP_THROW_UNLESS(num_disparities >= 2 && num_disparities <= 1024,
                  "StereoOptions.num_disparities = " << num_disparities << ": must be in 2..1024");
  TP_THROW_UNLESS(min_disparity >= 0,
                  "StereoOptions.min_disparity = " << min_disparity << ": must be >= 0");
  TP_THROW_UNLESS(
      texture_window == 0 ||
          (texture_window >= 3 && texture_window <= 31 && texture_window % 2 == 1),
      "StereoOptions.texture_window = " << texture_window << ": must be 0 or odd in 3..31");
  TP_THROW_UNLESS(std::isfinite(min_texture) && min_texture >= 0,
                  "StereoOptions.min_texture = " << min_texture << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(texture_noise_factor),
                  "StereoOptions.texture_noise_factor = " << texture_noise_factor
                                                          << ": must be finite (<= 0 = off)");
  TP_THROW_UNLESS(std::isfinite(min_score),
                  "StereoOptions.min_score = " << min_score << ": must be finite");
  TP_THROW_UNLESS(std::isfinite(uniqueness) && uniqueness >= 0,
                  "StereoOptions.uniqueness = " << uniqueness << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(speckle_range) && speckle_range >= 0,
                  "StereoOptions.speckle_range = " << speckle_range << ": must be >= 0");
  TP_THROW_UNLESS(fill_gap >= 0 && fill_gap <= 1024,
                  "StereoOptions.fill_gap = " << fill_gap << ": must be in 0..1024");
  TP_THROW_UNLESS(std::isfinite(fill_range) && fill_range >= 0,
                  "StereoOptions.fill_range = " << fill_range << ": must be >= 0");
  TP_THROW_UNLESS(sgm_paths == 4 || sgm_paths == 8,
                  "StereoOptions.sgm_paths = " << sgm_paths << ": must be 4 or 8");
  TP_THROW_UNLESS(std::isfinite(sgm_p1) && sgm_p1 >= 0,
                  "StereoOptions.sgm_p1 = " << sgm_p1 << ": must be >= 0");
  TP_THROW_UNLESS(std::isfinite(sgm_p2) && sgm_p2 >= sgm_p1,
                  "StereoOptions.sgm_p2 = " << sgm_p2 << ": must be >= sgm_p1 = " << sgm_p1);
}

void CheckPartnerShift(const Eigen::Vector2d& shift1) {
  TP_THROW_UNLESS(
      std::isfinite(shift1.x()) && std::isfinite(shift1.y()) && shift1.norm() > 1e-3 &&
          shift1.norm() < 20,
      "stereo: partner 1 shift (" << shift1.x() << ", " << shift1.y() << ") is degenerate");
}

}  // namespace tp::acq
