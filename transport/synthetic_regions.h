// Synthetic textured regions shaped like what the acquisition node emits: the points of a blob in
// a depth map, in scan order, back-projected through a pinhole camera onto a smooth bumpy surface
// with depth noise, moved into the world frame by a fixed camera pose, with a striped texture plus
// colour noise. Used by the codec test and benchmark, tp_publish_synthetic and the DDS tests, so
// every stage sees the same known data; deterministic for a given seed.
#pragma once

#include <cstdint>
#include <string>

#include "acquisition/point_region.h"

namespace tp::transport {

struct SyntheticRegionOptions {
  int num_points = 10000;        // exact number of points in the region
  double distance_m = 1.5;       // surface distance from the virtual camera (m)
  double focal_px = 525;         // virtual camera focal length (px)
  double depth_noise_m = 0.001;  // σ of Gaussian noise along the ray (m); stereo-like
  int color_noise = 3;           // uniform colour noise, ± levels
  uint64_t seed = 1;
  void Check() const;  // throws tp::InputError naming the field
};

// Region `region_id` of `source` at `frame_index` (the blob moves a little from frame to frame);
// box set (UpdateBox), frame_id "world", timestamp_s = frame_index / 30, capture_wall_ns 0
// (unknown: a caller that publishes it as a capture sets the stamp).
acq::PointRegion MakeSyntheticRegion(const std::string& source, uint32_t region_id,
                                     int64_t frame_index, const SyntheticRegionOptions& options);

}  // namespace tp::transport
