#include "local_station/voxel_mesh.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <map>
#include <random>
#include <set>

#include "core/check.h"

namespace tp::station {
namespace {

using Vec3 = Eigen::Vector3d;

bool Inside(const std::set<std::array<int, 3>>& s, const Vec3& p, double v) {
  return s.count({static_cast<int>(std::lround(p.x() / v)),
                  static_cast<int>(std::lround(p.y() / v)),
                  static_cast<int>(std::lround(p.z() / v))}) > 0;
}

TEST(VoxelMeshTest, FlatFacesMergeIntoTwoTrianglesEach) {
  std::vector<Eigen::Vector3i> one{{0, 0, 0}};
  EXPECT_EQ(GreedyVoxelMesh(one, 0.01, "one").triangles.size(), 12u);
  std::vector<Eigen::Vector3i> block;
  for (int x = 0; x < 4; ++x)
    for (int y = 0; y < 3; ++y)
      for (int z = 0; z < 5; ++z) block.emplace_back(x, y, z);
  const haptic::TriangleMesh m = GreedyVoxelMesh(block, 0.01, "block");
  EXPECT_EQ(m.triangles.size(), 12u);  // a box: 6 rectangles
  // Total area = the box's surface 2 (4*3 + 3*5 + 4*5) cm^2.
  double area = 0;
  for (const auto& t : m.triangles)
    area += 0.5 *
            (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]).norm();
  EXPECT_NEAR(area, 2 * (12 + 15 + 20) * 1e-4, 1e-12);
}

// Random blobs: every triangle's winding normal points out of the voxel union, and a box probe
// collides with the merged model exactly where it collides with haptic_ctrl's per-voxel boxes.
TEST(VoxelMeshTest, SameSolidAndOutwardNormalsAsPerVoxelBoxes) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  const double v = 0.005;
  // A solid ball (dense grid of points), a plate above it and a few scattered voxels.
  std::vector<Vec3> points;
  for (double x = -0.04; x <= 0.04; x += 0.002)
    for (double y = -0.04; y <= 0.04; y += 0.002)
      for (double z = -0.04; z <= 0.04; z += 0.002)
        if (Vec3(x, y, z).norm() < 0.035) points.emplace_back(x, y, z);
  for (double x = -0.05; x <= 0.05; x += 0.002)
    for (double y = -0.03; y <= 0.05; y += 0.002) points.emplace_back(x, y, 0.045);
  for (int i = 0; i < 60; ++i) points.emplace_back(u(rng), u(rng), u(rng));
  const std::vector<Eigen::Vector3i> vox = OccupiedVoxels(points, {v, 1});
  std::set<std::array<int, 3>> set;
  for (const auto& p : vox) set.insert({p.x(), p.y(), p.z()});
  const haptic::TriangleMesh merged = GreedyVoxelMesh(vox, v, "blob");
  const haptic::TriangleMesh boxes = haptic::VoxelBoxMesh(points, v, "blob");
  EXPECT_LT(merged.triangles.size(), boxes.triangles.size() / 2);
  const double eps = 1e-4;
  for (const auto& t : merged.triangles) {
    const Vec3 a = merged.vertices[t[0]], b = merged.vertices[t[1]], c = merged.vertices[t[2]];
    const Vec3 n = (b - a).cross(c - a).normalized();
    const Vec3 m = (a + b + c) / 3;
    ASSERT_FALSE(Inside(set, m + eps * n, v)) << m.transpose();
    ASSERT_TRUE(Inside(set, m - eps * n, v)) << m.transpose();
  }
  auto a = haptic::CollisionModel::FromMesh(merged, "merged");
  auto b = haptic::CollisionModel::FromMesh(boxes, "boxes");
  haptic::BoxProbe probe(Vec3(0.03, 0.02, 0.007));
  int hits = 0;
  for (int i = 0; i < 3000; ++i) {
    const Vec3 c(1.6 * u(rng), 1.6 * u(rng), 1.6 * u(rng));
    const bool ca = probe.Collides(*a, c), cb = probe.Collides(*b, c);
    ASSERT_EQ(ca, cb) << c.transpose();
    hits += ca;
  }
  EXPECT_GT(hits, 300);
  EXPECT_LT(hits, 2700);
}

TEST(VoxelMeshTest, MinPointsAndBadInput) {
  std::vector<Vec3> p{{0, 0, 0}, {0.001, 0, 0}, {0.5, 0.5, 0.5}, {std::nan(""), 0, 0}};
  EXPECT_EQ(OccupiedVoxels(p, {0.01, 1}).size(), 2u);
  EXPECT_EQ(OccupiedVoxels(p, {0.01, 2}).size(), 1u);
  EXPECT_THAT([] { GreedyVoxelMesh({}, 0.01, "ctx"); },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("ctx: no voxels")));
  EXPECT_THAT(
      [&] {
        OccupiedVoxels(p, {0.01, 0});
      },
      ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("min_points")));
  std::vector<Eigen::Vector3i> far{{0, 0, 0}, {5000, 0, 0}};
  EXPECT_THAT([&] { GreedyVoxelMesh(far, 0.01, "ctx"); },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("exceeds 4096")));
}

// The coloured mesher with one colour class (rgb_quantum 256) is the plain one, triangle for
// triangle; with exact colours it only splits rectangles, never changes the surface.
TEST(VoxelMeshTest, ColouredMeshIsThePlainOneSplitByColour) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-0.03, 0.03);
  std::uniform_int_distribution<int> c(0, 255);
  std::vector<Vec3> pts;
  std::vector<std::array<uint8_t, 3>> rgb;
  for (int i = 0; i < 20000; ++i) {
    pts.emplace_back(u(rng), u(rng), 0.2 * u(rng));
    // Two colours split at x = 0, with noise: mean colours vary per voxel.
    const uint8_t r = static_cast<uint8_t>(pts.back().x() < 0 ? 200 + c(rng) % 50 : c(rng) % 50);
    rgb.push_back({r, 100, static_cast<uint8_t>(255 - r)});
  }
  const VoxelSetOptions o{0.005, 2};
  std::vector<Eigen::Vector3i> voxels;
  std::vector<std::array<uint8_t, 3>> vrgb;
  OccupiedVoxelsColored(pts, rgb, o, &voxels, &vrgb);
  EXPECT_EQ(voxels, OccupiedVoxels(pts, o));  // same voxels, same order
  ASSERT_EQ(vrgb.size(), voxels.size());
  const haptic::TriangleMesh plain = GreedyVoxelMesh(voxels, 0.005, "plain");
  const ColoredMesh one = GreedyVoxelMeshColored(voxels, vrgb, 0.005, 256, "one class");
  EXPECT_EQ(one.mesh.vertices, plain.vertices);
  EXPECT_EQ(one.mesh.triangles, plain.triangles);
  ASSERT_EQ(one.rgb.size(), plain.triangles.size());
  double area_plain = 0, area_exact = 0;
  auto area = [](const haptic::TriangleMesh& m, double* a) {
    for (const auto& t : m.triangles)
      *a += 0.5 *
            (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]).norm();
  };
  const ColoredMesh exact = GreedyVoxelMeshColored(voxels, vrgb, 0.005, 1, "exact");
  area(plain, &area_plain);
  area(exact.mesh, &area_exact);
  EXPECT_NEAR(area_exact, area_plain, 1e-12);  // the same surface
  EXPECT_GT(exact.mesh.triangles.size(), plain.triangles.size());
  // Exact colours: every triangle has the mean colour of the voxel it bounds (the voxel whose
  // centre is half a voxel inside the triangle's centroid, along its normal).
  std::map<std::array<int, 3>, std::array<uint8_t, 3>> colour_of;
  for (size_t i = 0; i < voxels.size(); ++i)
    colour_of[{voxels[i].x(), voxels[i].y(), voxels[i].z()}] = vrgb[i];
  const haptic::TriangleMesh& m = exact.mesh;
  for (size_t t = 0; t < m.triangles.size(); t += 2) {
    const auto& f = m.triangles[t];
    const Vec3 n = (m.vertices[f[1]] - m.vertices[f[0]]).cross(m.vertices[f[2]] - m.vertices[f[0]]);
    const Vec3 inner = m.vertices[f[0]] - 0.5 * 0.005 * n.normalized();  // a corner, moved inside
    const Vec3 probe = inner + 0.25 * 0.005 *
                                   ((m.vertices[f[1]] - m.vertices[f[0]]).normalized() +
                                    (m.vertices[f[2]] - m.vertices[f[0]]).normalized());
    const std::array<int, 3> k = {static_cast<int>(std::lround(probe.x() / 0.005)),
                                  static_cast<int>(std::lround(probe.y() / 0.005)),
                                  static_cast<int>(std::lround(probe.z() / 0.005))};
    ASSERT_TRUE(colour_of.count(k)) << "triangle " << t;
    EXPECT_EQ(exact.rgb[t], colour_of[k]) << "triangle " << t;
  }
  EXPECT_THAT([&] { GreedyVoxelMeshColored(voxels, {}, 0.005, 1, "piece t0 region 1"); },
              ::testing::ThrowsMessage<InputError>(
                  ::testing::HasSubstr("piece t0 region 1: 0 colours for")));
  EXPECT_THAT(
      [&] { GreedyVoxelMeshColored(voxels, vrgb, 0.005, 0, "piece"); },
      ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("rgb_quantum must be in 1..256")));
}

}  // namespace
}  // namespace tp::station
