#include "acquisition/fusion.h"

#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "core/check.h"

namespace tp::acq {

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZRGB>;

// Voxel indices must stay well inside int32 (pcl::VoxelGrid computes them as int).
constexpr double kMaxVoxelIndex = static_cast<double>(1 << 30);

// pcl::VoxelGrid's own limit: (dx+1)(dy+1)(dz+1) voxels must fit an int32; we keep blocks whose
// extent plus two voxels per axis (float rounding of (max - min) / leaf) fits.
constexpr double kMaxVoxelsPerBlock = static_cast<double>(std::numeric_limits<int32_t>::max());

pcl::PointXYZRGB ToPcl(const Eigen::Vector3f& p, const Rgb8& c) {
  pcl::PointXYZRGB q;
  q.x = p.x();
  q.y = p.y();
  q.z = p.z();
  q.r = c[0];
  q.g = c[1];
  q.b = c[2];
  q.a = 255;
  return q;
}

void VoxelFilter(const Cloud::Ptr& in, float leaf, Cloud* out) {
  pcl::VoxelGrid<pcl::PointXYZRGB> grid;
  grid.setInputCloud(in);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.setDownsampleAllData(true);  // average the colour too
  grid.filter(*out);
}

}  // namespace

void FusionOptions::Check() const {
  TP_THROW_UNLESS(std::isfinite(leaf_size_m) && leaf_size_m > 0,
                  "fusion: leaf_size_m must be > 0, got " << leaf_size_m);
  TP_THROW_UNLESS(std::isfinite(max_abs_coordinate_m) && max_abs_coordinate_m > 0,
                  "fusion: max_abs_coordinate_m must be > 0, got " << max_abs_coordinate_m);
  TP_THROW_UNLESS(!voxel || max_abs_coordinate_m / leaf_size_m < kMaxVoxelIndex,
                  "fusion: leaf_size_m " << leaf_size_m << " is too small for max_abs_coordinate_m "
                                         << max_abs_coordinate_m
                                         << " (voxel indices would overflow 32 bits; "
                                         << "their ratio must stay below 2^30)");
  TP_THROW_UNLESS(sor_k >= 1, "fusion: sor_k must be >= 1, got " << sor_k);
  TP_THROW_UNLESS(std::isfinite(sor_stddev_mul) && sor_stddev_mul > 0,
                  "fusion: sor_stddev_mul must be > 0, got " << sor_stddev_mul);
  TP_THROW_UNLESS(std::isfinite(radius_m) && radius_m > 0,
                  "fusion: radius_m must be > 0, got " << radius_m);
  TP_THROW_UNLESS(radius_min_neighbors >= 1,
                  "fusion: radius_min_neighbors must be >= 1, got " << radius_min_neighbors);
}

FusionReport FusePoints(const std::vector<Eigen::Vector3f>& points, const std::vector<Rgb8>& colors,
                        const FusionOptions& options, std::vector<Eigen::Vector3f>* out_points,
                        std::vector<Rgb8>* out_colors) {
  TP_CHECK(out_points != nullptr && out_colors != nullptr);
  TP_CHECK(out_points != &points && out_colors != &colors);
  options.Check();
  TP_THROW_UNLESS(colors.size() == points.size(),
                  "fusion: " << points.size() << " points but " << colors.size() << " colours");
  FusionReport rep;
  rep.input = static_cast<int64_t>(points.size());
  out_points->clear();
  out_colors->clear();

  // 0. Valid points only.
  Cloud::Ptr cloud(new Cloud);
  cloud->reserve(points.size());
  const float lim = static_cast<float>(options.max_abs_coordinate_m);
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (!p.allFinite()) {
      ++rep.non_finite;
      continue;
    }
    if (p.cwiseAbs().maxCoeff() > lim) {
      ++rep.out_of_range;
      continue;
    }
    cloud->push_back(ToPcl(p, colors[i]));
  }

  // 1. Voxel grid, in blocks that fit pcl::VoxelGrid's int32 index.
  if (options.voxel && !cloud->empty()) {
    const float leaf = static_cast<float>(options.leaf_size_m);
    const float inv = 1.0f / leaf;  // as pcl::VoxelGrid computes it (float)
    auto voxel_of = [inv](float v) { return static_cast<int64_t>(std::floor(v * inv)); };
    Eigen::Array<int64_t, 3, 1> vmin, vmax;
    vmin.setConstant(std::numeric_limits<int64_t>::max());
    vmax.setConstant(std::numeric_limits<int64_t>::min());
    for (const auto& q : cloud->points) {
      const Eigen::Array<int64_t, 3, 1> v(voxel_of(q.x), voxel_of(q.y), voxel_of(q.z));
      vmin = vmin.min(v);
      vmax = vmax.max(v);
    }
    // Block sizes in voxels: the whole extent, halving the largest axis until a block fits.
    Eigen::Array<double, 3, 1> block = (vmax - vmin + 1).cast<double>();
    auto fits = [](const Eigen::Array<double, 3, 1>& b) {
      return (b[0] + 2) * (b[1] + 2) * (b[2] + 2) <= kMaxVoxelsPerBlock;
    };
    while (!fits(block)) {
      int axis = 0;
      block.maxCoeff(&axis);
      block[axis] = std::ceil(block[axis] / 2);
    }
    const Eigen::Array<int64_t, 3, 1> bsize = block.cast<int64_t>();
    const Eigen::Array<int64_t, 3, 1> nblocks = (vmax - vmin) / bsize + 1;  // per axis
    Cloud::Ptr voxelised(new Cloud);
    if ((nblocks == 1).all()) {
      VoxelFilter(cloud, leaf, voxelised.get());
      rep.voxel_blocks = 1;
    } else {
      // Sort the points by block and filter each non-empty block on its own.
      // Keyed by the block's three indices (their product could overflow a single int64 key).
      std::vector<std::pair<std::array<int64_t, 3>, int>> keyed(cloud->size());
      for (size_t i = 0; i < cloud->size(); ++i) {
        const auto& q = (*cloud)[i];
        const Eigen::Array<int64_t, 3, 1> v(voxel_of(q.x), voxel_of(q.y), voxel_of(q.z));
        const Eigen::Array<int64_t, 3, 1> b = (v - vmin) / bsize;
        keyed[i] = {{b[0], b[1], b[2]}, static_cast<int>(i)};
      }
      std::sort(keyed.begin(), keyed.end());
      Cloud::Ptr part(new Cloud);
      Cloud filtered;
      for (size_t s = 0; s < keyed.size();) {
        size_t e = s;
        part->clear();
        while (e < keyed.size() && keyed[e].first == keyed[s].first)
          part->push_back((*cloud)[keyed[e++].second]);
        VoxelFilter(part, leaf, &filtered);
        *voxelised += filtered;
        ++rep.voxel_blocks;
        s = e;
      }
    }
    cloud = voxelised;
  }
  rep.after_voxel = static_cast<int64_t>(cloud->size());

  // 2. Radius outlier removal.
  if (options.radius && !cloud->empty()) {
    pcl::RadiusOutlierRemoval<pcl::PointXYZRGB> ror;
    ror.setInputCloud(cloud);
    ror.setRadiusSearch(options.radius_m);
    ror.setMinNeighborsInRadius(options.radius_min_neighbors);
    Cloud::Ptr kept(new Cloud);
    ror.filter(*kept);
    rep.radius_removed = static_cast<int64_t>(cloud->size() - kept->size());
    cloud = kept;
  }

  // 3. Statistical outlier removal (needs neighbours to be meaningful).
  if (options.statistical && cloud->size() > 2) {
    pcl::StatisticalOutlierRemoval<pcl::PointXYZRGB> sor;
    sor.setInputCloud(cloud);
    sor.setMeanK(std::min<int>(options.sor_k, static_cast<int>(cloud->size()) - 1));
    sor.setStddevMulThresh(options.sor_stddev_mul);
    Cloud::Ptr kept(new Cloud);
    sor.filter(*kept);
    rep.statistical_removed = static_cast<int64_t>(cloud->size() - kept->size());
    cloud = kept;
  }

  out_points->reserve(cloud->size());
  out_colors->reserve(cloud->size());
  for (const auto& q : cloud->points) {
    out_points->emplace_back(q.x, q.y, q.z);
    out_colors->push_back({q.r, q.g, q.b});
  }
  rep.output = static_cast<int64_t>(out_points->size());
  return rep;
}

FusionReport FuseRegions(const std::vector<PointRegion>& regions, const FusionOptions& options,
                         const std::string& source, PointRegion* out) {
  TP_CHECK(out != nullptr);
  options.Check();
  std::vector<Eigen::Vector3f> points;
  std::vector<Rgb8> colors;
  size_t total = 0;
  for (const PointRegion& r : regions) total += r.points.size();
  points.reserve(total);
  colors.reserve(total);
  std::string frame_id = regions.empty() ? std::string("world") : regions.front().frame_id;
  int64_t frame_index = -1;
  double timestamp_s = 0;
  for (const PointRegion& r : regions) {
    TP_THROW_UNLESS(r.frame_id == frame_id, "fusion: region " << r.region_id << " of '" << r.source
                                                              << "' is in frame '" << r.frame_id
                                                              << "', the first region's is '"
                                                              << frame_id << "'");
    TP_THROW_UNLESS(r.colors.size() == r.points.size(),
                    "fusion: region " << r.region_id << " of '" << r.source << "' has "
                                      << r.points.size() << " points but " << r.colors.size()
                                      << " colours");
    points.insert(points.end(), r.points.begin(), r.points.end());
    colors.insert(colors.end(), r.colors.begin(), r.colors.end());
    frame_index = std::max(frame_index, r.frame_index);
    timestamp_s = std::max(timestamp_s, r.timestamp_s);
  }
  out->source = source;
  out->region_id = 0;
  out->frame_index = frame_index;
  out->timestamp_s = timestamp_s;
  out->frame_id = frame_id;
  const FusionReport rep = FusePoints(points, colors, options, &out->points, &out->colors);
  out->UpdateBox();
  return rep;
}

}  // namespace tp::acq
