#include "haptic_ctrl/collision_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "core/check.h"

namespace tp::haptic {
namespace {

using Vec3 = Eigen::Vector3d;
using ::testing::HasSubstr;

// A cube of side `side` centred at `c` (one voxel).
TriangleMesh Cube(const Vec3& c, double side) {
  TriangleMesh m = VoxelBoxMesh({Vec3::Zero()}, side, "cube");
  for (auto& v : m.vertices) v += c;
  return m;
}

TEST(CollisionModelTest, BoxProbeKnownAnswers) {
  const auto model = CollisionModel::FromMesh(Cube(Vec3::Zero(), 0.1), "cube");
  EXPECT_EQ(model->num_triangles(), 12);
  BoxProbe probe(Vec3(0.02, 0.02, 0.02));
  // Faces of the cube at +-0.05, probe half side 0.01: touching at 0.06.
  EXPECT_TRUE(probe.Collides(*model, Vec3(0.0595, 0, 0)));
  EXPECT_FALSE(probe.Collides(*model, Vec3(0.0605, 0, 0)));
  EXPECT_TRUE(probe.Collides(*model, Vec3(0, 0, -0.0595)));
  double d;
  int tri;
  Vec3 pb, pm;
  ASSERT_TRUE(probe.Nearest(*model, Vec3(0.08, 0.01, 0.0), &d, &tri, &pb, &pm));
  EXPECT_NEAR(d, 0.02, 1e-9);  // 0.08 - 0.01 - 0.05
  EXPECT_NEAR(model->normal(tri).x(), 1.0, 1e-12);
  EXPECT_NEAR(pm.x(), 0.05, 1e-9);
}

TEST(CollisionModelTest, FromPointsBlocksLikeTheSurface) {
  // Points on the plane x = 0.2 (|y|, |z| <= 0.1, 5 mm apart), 1 cm voxels: a slab 1 cm thick.
  std::vector<Vec3> pts;
  for (double y = -0.1; y <= 0.1; y += 0.005)
    for (double z = -0.1; z <= 0.1; z += 0.005) pts.emplace_back(0.2, y, z);
  const auto model = CollisionModel::FromPoints(pts, 0.01, "points");
  BoxProbe probe(Vec3(0.02, 0.02, 0.02));
  EXPECT_FALSE(probe.Collides(*model, Vec3(0.18, 0, 0)));  // 0.18 + 0.01 < 0.195
  EXPECT_TRUE(probe.Collides(*model, Vec3(0.186, 0, 0)));
  EXPECT_TRUE(probe.Collides(*model, Vec3(0.2, 0.05, 0)));  // inside the slab
  EXPECT_FALSE(probe.Collides(*model, Vec3(0.216, 0, 0)));  // behind it
}

TEST(CollisionModelTest, BadInput) {
  TriangleMesh m = Cube(Vec3::Zero(), 0.1);
  m.vertices[3].y() = std::nan("");
  EXPECT_THAT([&] { CollisionModel::FromMesh(m, "dock.ply"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("dock.ply: vertex 3 is not finite")));
  m = Cube(Vec3::Zero(), 0.1);
  m.triangles[5][1] = 99;
  EXPECT_THAT([&] { CollisionModel::FromMesh(m, "dock.ply"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("triangle 5 has a vertex index")));
  m = Cube(Vec3::Zero(), 0.1);
  m.triangles[0] = Eigen::Vector3i(0, 0, 1);
  EXPECT_THAT([&] { CollisionModel::FromMesh(m, "dock.ply"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("degenerate")));
  EXPECT_THAT([&] { CollisionModel::FromMesh(TriangleMesh(), "empty"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("no triangles")));
  EXPECT_THAT([&] { CollisionModel::FromPoints({Vec3(0, std::nan(""), 0)}, 0.01, "pts"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("pts: point 0 is not finite")));
  EXPECT_THAT([&] { CollisionModel::FromPoints({Vec3(0, 0, 0)}, -1, "pts"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("voxel size")));
}

}  // namespace
}  // namespace tp::haptic
