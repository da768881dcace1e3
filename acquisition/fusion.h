// Fusion of all triples' textured points in the world frame (issue 3, part 5): voxel down-sampling
// with colour averaging, then outlier removal, with PCL's filters (pcl::VoxelGrid,
// pcl::RadiusOutlierRemoval, pcl::StatisticalOutlierRemoval on pcl::PointXYZRGB). PCL stays inside
// fusion.cc: this header needs Eigen and the standard library only.
//
// Stages, in order, each optional:
//  0. Input hygiene: points with a non-finite coordinate, or farther than max_abs_coordinate_m from
//     the origin on any axis, are dropped and counted (never an exception: a stream goes on).
//  1. Voxel grid (leaf_size_m cube, voxels aligned to multiples of the leaf from the world origin):
//     one output point per occupied voxel, at the centroid of its points, colour the per-channel
//     mean (rounded). pcl::VoxelGrid refuses extents whose voxel count overflows a 32-bit int (it
//     warns and returns the input unfiltered); we split the bounding box into blocks that each fit,
//     aligned to the voxel grid (a voxel is never cut), and filter the non-empty blocks one by one,
//     so any extent works and the answer is the same as one grid.
//  2. Radius outlier removal: a point with fewer than radius_min_neighbors others within radius_m
//  is
//     removed. An absolute test, so it removes isolated far outliers however many there are (and is
//     run first: they would inflate the statistics of the next stage).
//  3. Statistical outlier removal: a point whose mean distance to its sor_k nearest neighbours
//  exceeds
//     the global mean of that quantity by more than sor_stddev_mul standard deviations is removed
//     (near-surface floaters, e.g. stereo mismatches). It always cuts the tail of that
//     distribution: on a clean voxelised surface about 1 % at 3 sigma, 1.5-5 % at 2 sigma, ~18 % at
//     1 sigma.
// Output order follows PCL (voxel order, then filter order): not the input order.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "acquisition/point_region.h"

namespace tp::acq {

struct FusionOptions {
  bool voxel = true;
  double leaf_size_m = 0.005;  // voxel edge, metres
  bool radius = true;
  double radius_m = 0.015;       // radius outlier removal: search radius, metres (3 leaves)
  int radius_min_neighbors = 4;  // ... and neighbours required within it
  bool statistical = true;
  int sor_k = 16;                       // neighbours for the mean distance
  double sor_stddev_mul = 3.0;          // threshold: mean + mul * stddev
  double max_abs_coordinate_m = 1.0e4;  // farther points are dropped as invalid (metres)

  // Throws tp::InputError naming the first bad field.
  void Check() const;
};

// What happened, in point counts.
struct FusionReport {
  int64_t input = 0;         // points given
  int64_t non_finite = 0;    // dropped: NaN/inf coordinate
  int64_t out_of_range = 0;  // dropped: beyond max_abs_coordinate_m
  int64_t after_voxel = 0;   // after the voxel grid (= valid input when voxel is off)
  int64_t voxel_blocks = 0;  // grid blocks filtered (1 unless the extent needed splitting)
  int64_t radius_removed = 0;
  int64_t statistical_removed = 0;
  int64_t output = 0;
};

// Fuses points with colours (one per point). Writes *out_points / *out_colors (cleared first; they
// may not alias the inputs). Throws InputError for bad options or if colors.size() !=
// points.size().
FusionReport FusePoints(const std::vector<Eigen::Vector3f>& points, const std::vector<Rgb8>& colors,
                        const FusionOptions& options, std::vector<Eigen::Vector3f>* out_points,
                        std::vector<Rgb8>* out_colors);

// Fuses the points of several regions (e.g. every triple's regions of one frame set, and/or their
// backgrounds). All regions must be in one frame (frame_id); the output has that frame_id, source
// `source`, frame_index and timestamp_s the largest of the inputs, region_id 0 and its box updated.
// Throws InputError naming the region (source and id) whose frame differs or whose colours do not
// match its points.
FusionReport FuseRegions(const std::vector<PointRegion>& regions, const FusionOptions& options,
                         const std::string& source, PointRegion* out);

}  // namespace tp::acq
