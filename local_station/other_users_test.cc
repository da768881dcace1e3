#include "local_station/other_users.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <atomic>
#include <set>
#include <thread>
#include <vector>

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

namespace tp::station {
namespace {

// The other users as the haptic loop's moving obstacles. Known answers: each box is the state's
// centre, rotation and half extents (the world frame is the controller's station frame); its
// stamp is the measured time given; its velocity is the finite difference of the centre over the
// measured times of the user's last two states ((0.02, -0.01, 0) m over 10 ms = (2, -1, 0) m/s),
// zero for a first state; a lost, stale or box-less user is left out; ids map back to stations.
TEST(OtherUsersTest, ObstaclesAreTheFreshBoxesWithTheirVelocities) {
  OtherUsers users;
  users.Note(BoxUser("station_b", {0.10, -0.20, 0.80}, {0.15, 0.11, 0.0125}), 10.000, 9.995);
  users.Note(BoxUser("station_b", {0.12, -0.21, 0.80}, {0.15, 0.11, 0.0125}), 10.010, 10.005);
  users.Note(BoxUser("station_c", {0.40, 0.00, 0.90}, {0.05, 0.05, 0.05}), 10.010, 10.008);
  UserStateSample none = BoxUser("station_d", {0, 0, 1}, {0.1, 0.1, 0.1});
  none.shape = HeldShape::kNone;
  users.Note(none, 10.010, 10.010);
  std::array<haptic::ObstacleBox, haptic::kMaxObstacles> boxes;
  ASSERT_EQ(users.Obstacles(10.02, 0.25, boxes.data(), haptic::kMaxObstacles), 2);
  const haptic::ObstacleBox& b = boxes[0];  // station_b (the map's order)
  EXPECT_EQ(users.StationOfObstacle(b.id), "station_b");
  EXPECT_EQ(users.StationOfObstacle(boxes[1].id), "station_c");
  EXPECT_NE(b.id, boxes[1].id);
  EXPECT_EQ(users.StationOfObstacle(12345), "");
  const UserStateSample& sb = users.users().at("station_b").state;
  EXPECT_EQ(b.box.centre, sb.world_from_object.translation);
  EXPECT_LT((b.box.rotation - sb.world_from_object.RotationMatrix()).norm(), 1e-15);
  EXPECT_EQ(b.box.half_extents, Eigen::Vector3d(0.15, 0.11, 0.0125));
  EXPECT_DOUBLE_EQ(b.stamp, 10.005);
  EXPECT_LT((b.velocity - Eigen::Vector3d(2.0, -1.0, 0.0)).norm(), 1e-9);
  EXPECT_EQ(boxes[1].velocity, Eigen::Vector3d::Zero());  // station_c: one state so far
  EXPECT_EQ(haptic::CheckObstacle(b), "");
  // Capacity: only as many as asked for.
  EXPECT_EQ(users.Obstacles(10.02, 0.25, boxes.data(), 1), 1);
  // Lost, then stale: left out.
  users.SetAlive("station_c", false);
  ASSERT_EQ(users.Obstacles(10.02, 0.25, boxes.data(), haptic::kMaxObstacles), 1);
  EXPECT_EQ(users.StationOfObstacle(boxes[0].id), "station_b");
  EXPECT_EQ(users.Obstacles(10.30, 0.25, boxes.data(), haptic::kMaxObstacles), 0);
}

// Measured time: the take time less the age by the wall clocks (5 ms here); a source clock ahead
// of ours (a negative age) counts as no age.
TEST(OtherUsersTest, MeasuredAtIsTheTakeTimeLessTheWallClockAge) {
  transport::ReceivedUserState r;
  r.receive_mono_ns = 100'000'000'000;
  r.receive_wall_ns = 1'700'000'000'000'000'000;
  r.state.source_wall_ns = r.receive_wall_ns - 5'000'000;
  EXPECT_NEAR(MeasuredAt(r), 100.0 - 0.005, 1e-9);
  r.state.source_wall_ns = r.receive_wall_ns + 3'000'000;
  EXPECT_DOUBLE_EQ(MeasuredAt(r), 100.0);
}

haptic::ObstacleState ForcesOf(const std::vector<std::pair<int, Eigen::Vector3d>>& in_contact,
                               int not_in_contact_id) {
  haptic::ObstacleState s;
  for (const auto& [id, f] : in_contact) {
    haptic::ObstacleForce& o = s.per_obstacle[s.count++];
    o.id = id;
    o.force = f;
    o.in_contact = true;
    o.weight = 1.0;
  }
  haptic::ObstacleForce& o = s.per_obstacle[s.count++];  // tracked, not touching: left out
  o.id = not_in_contact_id;
  o.force = Eigen::Vector3d(9, 9, 9);
  o.in_contact = false;
  o.weight = 1.0;
  return s;
}

// The seqlock hand-off from the loop: a read gives the entries in contact of the last write, and
// a reader racing a writer never sees a torn write (every write's forces are id * (k, 2k, -k) for
// its sequence k, with 1 + (k mod 3) entries; a torn read would mix two writes). The race part is
// a stress test: a writer that publishes its sequence before its data was NOT caught in 200 000
// writes on the 2-core development machine (the window is a few nanoseconds); it is here for the
// ThreadSanitizer run (make test-tsan), which sees the accesses whatever the timing.
TEST(UserForceBoardTest, ReadsTheLastCompleteWrite) {
  UserForceBoard board;
  std::array<UserForceBoard::Entry, haptic::kMaxTracked> out;
  EXPECT_EQ(board.Read(&out), 0);
  board.Write(ForcesOf({{3, {1, 2, 3}}, {5, {-1, 0, 0.5}}}, 7));
  ASSERT_EQ(board.Read(&out), 2);
  EXPECT_EQ(out[0].id, 3);
  EXPECT_EQ(out[0].force, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(out[1].id, 5);
  EXPECT_EQ(out[1].force, Eigen::Vector3d(-1, 0, 0.5));
  board.Write(haptic::ObstacleState{});
  EXPECT_EQ(board.Read(&out), 0);

  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (int k = 1; k <= 200000; ++k) {
      std::vector<std::pair<int, Eigen::Vector3d>> v;
      for (int i = 1; i <= 1 + k % 3; ++i) v.push_back({i, i * Eigen::Vector3d(k, 2 * k, -k)});
      board.Write(ForcesOf(v, 99));
    }
    done = true;
  });
  long reads = 0, torn = 0;
  while (!done) {
    const int n = board.Read(&out);
    ++reads;
    if (n == 0) continue;
    const double k = out[0].force.x();
    bool ok = n == 1 + static_cast<int>(k) % 3;
    for (int i = 0; i < n; ++i)
      ok = ok && out[i].id == i + 1 && out[i].force == (i + 1) * Eigen::Vector3d(k, 2 * k, -k);
    torn += ok ? 0 : 1;
  }
  writer.join();
  EXPECT_GT(reads, 0);
  EXPECT_EQ(torn, 0) << "of " << reads << " reads";
}

}  // namespace
}  // namespace tp::station
