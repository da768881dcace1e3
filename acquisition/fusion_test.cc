#include "acquisition/fusion.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <tuple>
#include <vector>

#include "core/check.h"

namespace tp::acq {
namespace {

using ::testing::HasSubstr;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();
const Rgb8 kGreen{0, 255, 0}, kRed{255, 0, 0}, kBlue{0, 0, 255};

FusionOptions VoxelOnly(double leaf = 0.005) {
  FusionOptions o;
  o.leaf_size_m = leaf;
  o.statistical = false;
  o.radius = false;
  return o;
}

FusionOptions StatisticalOnly(double mul) {
  FusionOptions o;
  o.voxel = false;
  o.radius = false;
  o.sor_stddev_mul = mul;
  return o;
}

// Plane z = a x + b y + c.
struct Plane {
  double a, b, c;
  double Distance(const Eigen::Vector3f& p) const {
    return std::abs(a * p.x() + b * p.y() + c - p.z()) / std::sqrt(a * a + b * b + 1);
  }
};

// Samples the plane over [0, side)^2 in x, y on a grid of `step`, offset by step/2.
void SamplePlaneGrid(const Plane& pl, double side, double step, std::vector<Eigen::Vector3f>* pts,
                     std::vector<Rgb8>* cols) {
  const int n = static_cast<int>(std::lround(side / step));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = (i + 0.5) * step, y = (j + 0.5) * step;
      pts->emplace_back(x, y, pl.a * x + pl.b * y + pl.c);
      cols->push_back(kGreen);
    }
}

TEST(FusionTest, HorizontalPlaneVoxelCountIsExact) {
  // 1 mm samples at 0.5, 1.5, ... mm: 5 x 5 samples in each 5 mm voxel of a 300 mm square, at a
  // height in the middle of a voxel layer: exactly 60 x 60 voxels, each centroid at the voxel
  // centre.
  std::vector<Eigen::Vector3f> pts, out;
  std::vector<Rgb8> cols, out_cols;
  SamplePlaneGrid({0, 0, 1.0025}, 0.3, 0.001, &pts, &cols);
  ASSERT_EQ(pts.size(), 90000u);
  const FusionReport rep = FusePoints(pts, cols, VoxelOnly(), &out, &out_cols);
  EXPECT_EQ(rep.input, 90000);
  EXPECT_EQ(rep.after_voxel, 3600);
  EXPECT_EQ(rep.output, 3600);
  EXPECT_EQ(rep.voxel_blocks, 1);
  ASSERT_EQ(out.size(), 3600u);
  // Float sums of 25 coordinates around 0.1-1 m: a few float ulps.
  constexpr double kCentroidTol = 1e-5;
  for (const Eigen::Vector3f& p : out) {
    const double cx = (std::floor(p.x() / 0.005) + 0.5) * 0.005;
    const double cy = (std::floor(p.y() / 0.005) + 0.5) * 0.005;
    EXPECT_NEAR(p.x(), cx, kCentroidTol);
    EXPECT_NEAR(p.y(), cy, kCentroidTol);
    EXPECT_NEAR(p.z(), 1.0025, kCentroidTol);
  }
  for (const Rgb8& c : out_cols) EXPECT_EQ(c, kGreen);
}

TEST(FusionTest, TiltedPlaneVoxelCountAndDistance) {
  // Over one leaf x leaf column, the plane z = a x + b y spans (|a| + |b|) leaf in z, so it crosses
  // 1 + |a| + |b| voxels on average. The 1 mm samples of a column reach only (leaf - step) of its
  // width, so the sampled span is (|a| + |b|)(leaf - step): 1 + 0.5 * 0.8 = 1.4 voxels per column,
  // 60 x 60 columns: 5040 occupied voxels (the average is exact for a random height; ours is
  // fixed).
  constexpr double kExpected = 3600 * (1 + 0.5 * (0.005 - 0.001) / 0.005);
  const Plane pl{0.3, 0.2, 1.0};
  std::vector<Eigen::Vector3f> pts, out;
  std::vector<Rgb8> cols, out_cols;
  SamplePlaneGrid(pl, 0.3, 0.001, &pts, &cols);
  const FusionReport rep = FusePoints(pts, cols, VoxelOnly(), &out, &out_cols);
  // Measured 5040. The tolerance allows for where the plane's height puts the voxel layers.
  constexpr double kCountTol = 0.02;
  EXPECT_GT(rep.after_voxel, kExpected * (1 - kCountTol));
  EXPECT_LT(rep.after_voxel, kExpected * (1 + kCountTol));
  // A voxel's centroid is a mean of coplanar points: on the plane (and surely within the half
  // diagonal leaf * sqrt(3) / 2 of it). Tolerance: float rounding of the sums.
  constexpr double kHalfDiagonal = 0.005 * 1.7320508 / 2;
  constexpr double kOnPlaneTol = 1e-5;
  double worst = 0;
  for (const Eigen::Vector3f& p : out) worst = std::max(worst, pl.Distance(p));
  EXPECT_LT(worst, kOnPlaneTol);
  EXPECT_LT(worst, kHalfDiagonal);
  std::printf(
      "[ fusion ] tilted plane: %lld points -> %lld voxels (expected ~%.0f), worst distance %.2e "
      "m\n",
      static_cast<long long>(rep.input), static_cast<long long>(rep.after_voxel), kExpected, worst);
}

// A noisy plane (random samples, 1 mm normal noise) with far outliers injected: colour tags which
// is which.
void NoisyPlaneWithOutliers(int n_in, int n_out, std::vector<Eigen::Vector3f>* pts,
                            std::vector<Rgb8>* cols) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> u(0, 0.5);
  std::normal_distribution<double> noise(0, 0.001);
  const Plane pl{0.1, -0.2, 0.8};
  for (int i = 0; i < n_in; ++i) {
    const double x = u(rng), y = u(rng);
    pts->emplace_back(x, y, pl.a * x + pl.b * y + pl.c + noise(rng));
    cols->push_back(kGreen);
  }
  // Outliers: uniform in a 2 m cube around the plane, at least 10 cm from it.
  std::uniform_real_distribution<double> box(-0.75, 1.25);
  int added = 0;
  while (added < n_out) {
    const Eigen::Vector3f p(box(rng), box(rng), box(rng) + 0.8);
    if (pl.Distance(p) < 0.1) continue;
    pts->push_back(p);
    cols->push_back(kRed);
    ++added;
  }
}

void CountTags(const std::vector<Rgb8>& cols, int* green, int* red) {
  *green = static_cast<int>(std::count(cols.begin(), cols.end(), kGreen));
  *red = static_cast<int>(cols.size()) - *green;
}

TEST(FusionTest, StatisticalOutlierRemovalKeepsInliers) {
  std::vector<Eigen::Vector3f> pts, out;
  std::vector<Rgb8> cols, out_cols;
  constexpr int kInliers = 20000, kOutliers = 200;
  NoisyPlaneWithOutliers(kInliers, kOutliers, &pts, &cols);
  // Alone, SOR needs 2 sigma here: 200 far outliers inflate the global statistics it thresholds.
  const FusionOptions opt = StatisticalOnly(2.0);
  const FusionReport rep = FusePoints(pts, cols, opt, &out, &out_cols);
  int green = 0, red = 0;
  CountTags(out_cols, &green, &red);
  std::printf(
      "[ fusion ] SOR k=%d mul=%.1f: %d inliers + %d outliers -> kept %d inliers, %d outliers\n",
      opt.sor_k, opt.sor_stddev_mul, kInliers, kOutliers, green, red);
  EXPECT_EQ(red, 0);
  constexpr double kMinInlierFraction = 0.99;
  EXPECT_GE(green, kMinInlierFraction * kInliers);
  EXPECT_EQ(rep.statistical_removed, kInliers + kOutliers - rep.output);
  EXPECT_EQ(rep.after_voxel, kInliers + kOutliers);
}

TEST(FusionTest, DefaultsRemoveOutliersAfterVoxels) {
  std::vector<Eigen::Vector3f> pts, out;
  std::vector<Rgb8> cols, out_cols;
  NoisyPlaneWithOutliers(50000, 200, &pts, &cols);
  FusionOptions opt;  // defaults: 5 mm voxels, radius 15 mm / 4 neighbours, SOR k = 16, 3 sigma
  const FusionReport rep = FusePoints(pts, cols, opt, &out, &out_cols);
  EXPECT_EQ(rep.radius_removed + rep.statistical_removed, rep.after_voxel - rep.output);
  // A far outlier is alone in its voxel, so it keeps its colour; mixed voxels cannot occur (>= 10
  // cm).
  int green = 0, red = 0;
  CountTags(out_cols, &green, &red);
  const int64_t inlier_voxels = rep.after_voxel - 200;
  std::printf(
      "[ fusion ] defaults: %lld points -> %lld voxels -> radius removed %lld, SOR removed %lld -> "
      "%lld "
      "(inlier voxels kept %d of %lld, outliers kept %d)\n",
      static_cast<long long>(rep.input), static_cast<long long>(rep.after_voxel),
      static_cast<long long>(rep.radius_removed), static_cast<long long>(rep.statistical_removed),
      static_cast<long long>(rep.output), green, static_cast<long long>(inlier_voxels), red);
  EXPECT_EQ(red, 0);
  EXPECT_GE(green, 0.98 * inlier_voxels);  // the SOR tail on the clean part: see the next test
}

// SOR cuts the tail of the mean-distance distribution whatever it holds: on a clean surface it
// removes its least-supported points (borders, stray voxels of the noise); the radius stage removes
// nothing there. Measured on 50000 points (1 mm noise), 14427 voxels, at the defaults: radius 0,
// SOR 154 (1.07 %); at 2 sigma SOR cuts 1.5-5 %, at 1 sigma ~18 %.
TEST(FusionTest, StatisticalDefaultsKeepACleanSurface) {
  std::vector<Eigen::Vector3f> pts, out;
  std::vector<Rgb8> cols, out_cols;
  NoisyPlaneWithOutliers(50000, 0, &pts, &cols);
  const FusionReport rep = FusePoints(pts, cols, FusionOptions{}, &out, &out_cols);
  constexpr double kMaxCleanLoss = 0.02;
  EXPECT_EQ(rep.radius_removed, 0);
  EXPECT_LE(rep.statistical_removed, kMaxCleanLoss * rep.after_voxel);
  std::printf(
      "[ fusion ] clean plane, defaults: %lld points -> %lld voxels -> %lld (SOR removed %lld)\n",
      static_cast<long long>(rep.input), static_cast<long long>(rep.after_voxel),
      static_cast<long long>(rep.output), static_cast<long long>(rep.statistical_removed));
}

TEST(FusionTest, RadiusOutlierRemoval) {
  std::vector<Eigen::Vector3f> pts, out;
  std::vector<Rgb8> cols, out_cols;
  constexpr int kInliers = 20000;
  NoisyPlaneWithOutliers(kInliers, 200, &pts, &cols);
  FusionOptions opt;
  opt.voxel = false;
  opt.statistical = false;
  opt.radius = true;
  opt.radius_m = 0.02;  // 20000 points on 0.25 m^2: ~100 neighbours within 2 cm on the plane
  opt.radius_min_neighbors = 5;
  const FusionReport rep = FusePoints(pts, cols, opt, &out, &out_cols);
  int green = 0, red = 0;
  CountTags(out_cols, &green, &red);
  EXPECT_EQ(red, 0);
  EXPECT_GE(green, 0.99 * kInliers);
  EXPECT_EQ(rep.radius_removed, static_cast<int64_t>(pts.size()) - rep.output);
}

TEST(FusionTest, ColourAveragingInOneVoxel) {
  const std::vector<Eigen::Vector3f> pts = {
      {0.001f, 0.001f, 0.001f}, {0.002f, 0.003f, 0.004f}, {0.012f, 0.0f, 0.0f}};
  const std::vector<Rgb8> cols = {kRed, kBlue, {10, 20, 30}};
  std::vector<Eigen::Vector3f> out;
  std::vector<Rgb8> out_cols;
  const FusionReport rep = FusePoints(pts, cols, VoxelOnly(), &out, &out_cols);
  ASSERT_EQ(rep.output, 2);
  ASSERT_EQ(out.size(), 2u);
  const int first = out[0].x() < 0.005f ? 0 : 1;
  EXPECT_NEAR(out[first].x(), 0.0015f, 1e-7);
  EXPECT_NEAR(out[first].y(), 0.002f, 1e-7);
  EXPECT_NEAR(out[first].z(), 0.0025f, 1e-7);
  // Per-channel mean, truncated (PCL's CentroidPoint): (255 + 0) / 2 -> 127.
  EXPECT_EQ(out_cols[first], (Rgb8{127, 0, 127}));
  EXPECT_EQ(out_cols[1 - first], (Rgb8{10, 20, 30}));
}

TEST(FusionTest, EmptyNonFiniteAndOutOfRange) {
  std::vector<Eigen::Vector3f> out = {{1, 2, 3}};
  std::vector<Rgb8> out_cols = {kRed};
  FusionReport rep = FusePoints({}, {}, FusionOptions{}, &out, &out_cols);
  EXPECT_TRUE(out.empty());
  EXPECT_TRUE(out_cols.empty());
  EXPECT_EQ(rep.input, 0);
  EXPECT_EQ(rep.output, 0);

  const std::vector<Eigen::Vector3f> pts = {{kNaN, 0, 0},       {0, kInf, 0}, {0, 0, -kInf},
                                            {0.1f, 0.1f, 0.1f}, {2e4f, 0, 0}, {0.1f, 0.101f, 0.1f}};
  const std::vector<Rgb8> cols(pts.size(), kGreen);
  rep = FusePoints(pts, cols, VoxelOnly(), &out, &out_cols);
  EXPECT_EQ(rep.input, 6);
  EXPECT_EQ(rep.non_finite, 3);
  EXPECT_EQ(rep.out_of_range, 1);
  EXPECT_EQ(rep.after_voxel, 1);  // the two valid points share a voxel
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].allFinite());
  // With the statistical filter on, a cloud too small for neighbours passes through.
  FusionOptions opt;
  opt.voxel = false;
  opt.radius = false;
  rep = FusePoints(pts, cols, opt, &out, &out_cols);
  EXPECT_EQ(rep.output, 2);
  // All invalid.
  rep = FusePoints({{kNaN, kNaN, kNaN}}, {kRed}, FusionOptions{}, &out, &out_cols);
  EXPECT_EQ(rep.non_finite, 1);
  EXPECT_EQ(rep.output, 0);
}

// 1 mm leaves over a 300 m extent: 3e5^3 voxels overflow pcl::VoxelGrid's int index (it would warn
// and return the input unfiltered). The split into grid-aligned blocks gives the same voxels as
// filtering each cluster on its own.
TEST(FusionTest, LargeExtentIsSplitIntoBlocks) {
  std::vector<Eigen::Vector3f> pts;
  std::vector<Rgb8> cols;
  const std::vector<Eigen::Vector3f> centres = {
      {0, 0, 0}, {300, 0, 0}, {0, 300, 0}, {0, 0, 300}, {300, 300, 300}};
  std::vector<std::vector<Eigen::Vector3f>> clusters;
  for (const Eigen::Vector3f& c : centres) {
    clusters.emplace_back();
    // 10^3 points at 0.25, 0.75, ... mm from the cluster corner: 5^3 voxels of 1 mm, 8 points each.
    for (int i = 0; i < 10; ++i)
      for (int j = 0; j < 10; ++j)
        for (int k = 0; k < 10; ++k) {
          const Eigen::Vector3f p = c + 0.0005f * Eigen::Vector3f(i + 0.5f, j + 0.5f, k + 0.5f);
          pts.push_back(p);
          cols.push_back(kGreen);
          clusters.back().push_back(p);
        }
  }
  std::vector<Eigen::Vector3f> out;
  std::vector<Rgb8> out_cols;
  const FusionReport rep = FusePoints(pts, cols, VoxelOnly(0.001), &out, &out_cols);
  EXPECT_GT(rep.voxel_blocks, 1);
  EXPECT_EQ(rep.after_voxel, 5 * 125);
  std::vector<Eigen::Vector3f> expected;
  for (const auto& cl : clusters) {
    std::vector<Eigen::Vector3f> o;
    std::vector<Rgb8> oc;
    const FusionReport r =
        FusePoints(cl, std::vector<Rgb8>(cl.size(), kGreen), VoxelOnly(0.001), &o, &oc);
    EXPECT_EQ(r.voxel_blocks, 1);
    EXPECT_EQ(r.output, 125);
    expected.insert(expected.end(), o.begin(), o.end());
  }
  auto less = [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return std::tie(a.x(), a.y(), a.z()) < std::tie(b.x(), b.y(), b.z());
  };
  std::sort(out.begin(), out.end(), less);
  std::sort(expected.begin(), expected.end(), less);
  ASSERT_EQ(out.size(), expected.size());
  for (size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i], expected[i]) << i;
}

TEST(FusionTest, BadInput) {
  std::vector<Eigen::Vector3f> out;
  std::vector<Rgb8> out_cols;
  const std::vector<Eigen::Vector3f> pts = {{0, 0, 0}, {1, 1, 1}};
  try {
    FusePoints(pts, {kRed}, FusionOptions{}, &out, &out_cols);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("2 points but 1 colours"));
  }
  FusionOptions bad;
  bad.leaf_size_m = 0;
  try {
    FusePoints(pts, {kRed, kRed}, bad, &out, &out_cols);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("leaf_size_m"));
  }
  bad = FusionOptions{};
  bad.leaf_size_m = 1e-6;  // 1e4 m / 1 um = 1e10 > 2^30
  try {
    FusePoints(pts, {kRed, kRed}, bad, &out, &out_cols);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("too small for max_abs_coordinate_m"));
  }
  bad = FusionOptions{};
  bad.sor_k = 0;
  EXPECT_THROW(FusePoints(pts, {kRed, kRed}, bad, &out, &out_cols), InputError);
}

TEST(FusionTest, FuseRegionsOfTwoTriples) {
  PointRegion a, b;
  a.source = "t0";
  a.region_id = 3;
  a.frame_index = 7;
  a.timestamp_s = 0.7;
  b.source = "t1";
  b.region_id = 1;
  b.frame_index = 7;
  b.timestamp_s = 0.7;
  // The same 1 mm grid square seen by both triples (b shifted by 0.2 mm): their points share
  // voxels.
  for (int i = 0; i < 50; ++i)
    for (int j = 0; j < 50; ++j) {
      a.points.emplace_back(0.0005f + 0.001f * i, 0.0005f + 0.001f * j, 1.0025f);
      a.colors.push_back(kRed);
      b.points.emplace_back(0.0007f + 0.001f * i, 0.0005f + 0.001f * j, 1.0025f);
      b.colors.push_back(kBlue);
    }
  PointRegion fused;
  const FusionReport rep = FuseRegions({a, b}, VoxelOnly(), "fused", &fused);
  EXPECT_EQ(rep.input, 5000);
  EXPECT_EQ(rep.output, 100);  // 10 x 10 voxels of 5 mm
  EXPECT_EQ(fused.num_points(), 100);
  EXPECT_EQ(fused.source, "fused");
  EXPECT_EQ(fused.frame_id, "world");
  EXPECT_EQ(fused.frame_index, 7);
  EXPECT_DOUBLE_EQ(fused.timestamp_s, 0.7);
  for (const Rgb8& c : fused.colors) EXPECT_EQ(c, (Rgb8{127, 0, 127}));  // half red, half blue
  EXPECT_NEAR(fused.box_min.z(), 1.0025f, 1e-5);
  EXPECT_NEAR(fused.box_max.x(), 0.0475f + 0.0001f, 1e-5);

  b.frame_id = "cam2";
  try {
    FuseRegions({a, b}, VoxelOnly(), "fused", &fused);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("region 1 of 't1'"));
    EXPECT_THAT(e.what(), HasSubstr("'cam2'"));
  }
  b.frame_id = "world";
  b.colors.pop_back();
  try {
    FuseRegions({a, b}, VoxelOnly(), "fused", &fused);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("region 1 of 't1' has 2500 points but 2499 colours"));
  }
  const FusionReport empty = FuseRegions({}, FusionOptions{}, "fused", &fused);
  EXPECT_EQ(empty.output, 0);
  EXPECT_EQ(fused.num_points(), 0);
}

}  // namespace
}  // namespace tp::acq
