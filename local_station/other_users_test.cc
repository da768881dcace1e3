#include "local_station/other_users.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <set>

namespace tp::station {
namespace {

using transport::HeldShape;
using transport::UserStateSample;

UserStateSample BoxUser(const std::string& id, const Eigen::Vector3d& centre,
                        const Eigen::Vector3d& half) {
  UserStateSample s;
  s.station_id = id;
  s.world_from_object =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())), centre);
  s.shape = HeldShape::kBox;
  s.box_half_extents = half;
  return s;
}

// Known answer: the 8 vertices are the corners world_from_object * (+-hx, +-hy, +-hz); the 12
// triangles cover the 6 faces, each outward (its normal points away from the centre and along one
// of the box's axes); the total area is the box's, 8 (hx hy + hy hz + hz hx).
TEST(OtherUsersTest, BoxPieceIsTheBoxWithOutwardTriangles) {
  const UserStateSample s = BoxUser("b", Eigen::Vector3d(0.1, -0.2, 0.8), {0.15, 0.1, 0.0125});
  const ColoredMesh m = BoxPiece(s.world_from_object, s.box_half_extents, {1, 2, 3});
  ASSERT_EQ(m.mesh.vertices.size(), 8u);
  ASSERT_EQ(m.mesh.triangles.size(), 12u);
  ASSERT_EQ(m.rgb.size(), 12u);
  EXPECT_EQ(m.rgb[5], (std::array<uint8_t, 3>{1, 2, 3}));
  const Rigid3d object_from_world = s.world_from_object.Inverse();
  for (const Eigen::Vector3d& v : m.mesh.vertices) {
    const Eigen::Vector3d c = object_from_world * v;
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(std::abs(c[a]), s.box_half_extents[a], 1e-12);
  }
  const Eigen::Matrix3d R = s.world_from_object.RotationMatrix();
  double area = 0;
  for (const Eigen::Vector3i& t : m.mesh.triangles) {
    const auto& v = m.mesh.vertices;
    const Eigen::Vector3d n = (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]);
    area += 0.5 * n.norm();
    const Eigen::Vector3d out = (v[t[0]] + v[t[1]] + v[t[2]]) / 3 - s.world_from_object.translation;
    EXPECT_GT(n.dot(out), 0) << "triangle " << t.transpose() << " faces inwards";
    const Eigen::Vector3d n_obj = R.transpose() * n.normalized();
    EXPECT_NEAR(n_obj.cwiseAbs().maxCoeff(), 1.0, 1e-12) << "not along a box axis";
  }
  const Eigen::Vector3d h = s.box_half_extents;
  EXPECT_NEAR(area, 8 * (h.x() * h.y() + h.y() * h.z() + h.z() * h.x()), 1e-12);
}

TEST(OtherUsersTest, DrawsAliveFreshBoxesWithStableDistinctKeys) {
  OtherUsers users;
  users.Note(BoxUser("station_b", {0, 0, 0.8}, {0.1, 0.1, 0.01}), 10.0);
  users.Note(BoxUser("station_c", {0.3, 0, 0.8}, {0.1, 0.1, 0.01}), 10.0);
  auto pieces = users.Pieces(10.05, 0.25);
  ASSERT_EQ(pieces.size(), 2u);
  const uint64_t kb = pieces[0].first, kc = pieces[1].first;
  EXPECT_NE(kb, kc);
  EXPECT_TRUE(kb & kOtherUserKeyBit);
  EXPECT_TRUE(kc & kOtherUserKeyBit);
  EXPECT_NE(pieces[0].second.rgb[0], pieces[1].second.rgb[0]);  // a colour per station
  // A newer state moves the box and keeps the key.
  users.Note(BoxUser("station_b", {0, 0.05, 0.8}, {0.1, 0.1, 0.01}), 10.1);
  pieces = users.Pieces(10.1, 0.25);
  ASSERT_EQ(pieces.size(), 2u);
  EXPECT_EQ(pieces[0].first, kb);
  EXPECT_NEAR(pieces[0].second.mesh.vertices[0].y() - (0.05 + 0),
              -0.1 * std::cos(0.3) - 0.1 * std::sin(0.3), 1e-12);
  // Stale: station_c's state is 0.3 s old at 10.3 s (bound 0.25 s), station_b's 0.2 s.
  pieces = users.Pieces(10.3, 0.25);
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_EQ(pieces[0].first, kb);
  // Lost: not drawn, counted; back with its next state, same key.
  users.SetAlive("station_b", false);
  EXPECT_TRUE(users.Pieces(10.3, 0.25).empty());
  EXPECT_EQ(users.stats().users_lost, 1);
  users.Note(BoxUser("station_b", {0, 0, 0.8}, {0.1, 0.1, 0.01}), 11.0);
  pieces = users.Pieces(11.0, 0.25);
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_EQ(pieces[0].first, kb);
  EXPECT_EQ(users.stats().users_seen, 2);
  EXPECT_EQ(users.Keys().size(), 2u);
  users.SetAlive("never_seen", false);  // no state yet: nothing to do
  EXPECT_EQ(users.users().size(), 2u);
}

TEST(OtherUsersTest, UsersWithoutABoxAreCountedNotDrawn) {
  OtherUsers users;
  UserStateSample idle = BoxUser("idle", {0, 0, 0.8}, {0.1, 0.1, 0.01});
  idle.shape = HeldShape::kNone;
  UserStateSample mesh = BoxUser("mesh", {0, 0, 0.8}, {0.1, 0.1, 0.01});
  mesh.shape = HeldShape::kMesh;
  mesh.mesh_id = "scalpel";
  users.Note(idle, 1.0);
  users.Note(mesh, 1.0);
  EXPECT_TRUE(users.Pieces(1.0, 0.25).empty());
  EXPECT_EQ(users.stats().not_drawable, 2);
  EXPECT_EQ(users.stats().states, 2);
}

}  // namespace
}  // namespace tp::station
