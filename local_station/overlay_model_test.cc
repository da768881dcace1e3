// The overlay's stage (overlay_model.h): reconciling snapshots with a recording sink.
#include "local_station/overlay_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "core/check.h"

namespace tp::station {
namespace {

using ::testing::ElementsAre;
using Vec3 = Eigen::Vector3d;

// What the overlay holds: overlay key -> the mesh set last; every call logged. Refuses (throws
// InputError, as LiveOverlay does for a bad mesh) the meshes in `refuse`.
struct RecordingSink : OverlayPieceSink {
  std::map<uint64_t, const ColoredMesh*> pieces;
  std::vector<std::string> log;
  std::set<const ColoredMesh*> refuse;
  void SetPiece(uint64_t key, const ColoredMesh& m) override {
    if (refuse.count(&m)) TP_THROW("bad piece");
    pieces[key] = &m;
    log.push_back("set " + std::to_string(key));
  }
  bool RemovePiece(uint64_t key) override {
    log.push_back("remove " + std::to_string(key));
    return pieces.erase(key) > 0;
  }
};

std::shared_ptr<const ColoredMesh> Mesh() {
  auto m = std::make_shared<ColoredMesh>();
  m->mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m->mesh.triangles = {{0, 1, 2}};
  m->rgb = {{200, 10, 10}};
  return m;
}

WorldPiece Piece(const PieceKey& key, uint64_t scene_version,
                 std::shared_ptr<const ColoredMesh> colored) {
  WorldPiece p;
  p.key = key;
  p.scene_version = scene_version;
  p.colored = std::move(colored);
  return p;
}

std::shared_ptr<const WorldSnapshot> Snapshot(uint64_t version, std::vector<WorldPiece> pieces) {
  auto s = std::make_shared<WorldSnapshot>();
  s->version = version;
  s->pieces = std::move(pieces);
  return s;
}

const PieceKey kBg{true, "", 0}, kA{false, "t0", 1}, kB{false, "t1", 7};

TEST(OverlayModelTest, OnlyChangedPiecesAreRebuiltAndGoneOnesRemoved) {
  OverlayModel model;
  RecordingSink sink;
  const auto bg = Mesh(), a1 = Mesh(), b1 = Mesh(), a2 = Mesh();
  EXPECT_FALSE(model.Reconcile(nullptr, &sink));
  ASSERT_TRUE(model.Reconcile(Snapshot(1, {Piece(kBg, 1, bg), Piece(kA, 2, a1)}), &sink));
  EXPECT_THAT(sink.log, ElementsAre("set 1", "set 2"));
  EXPECT_EQ(model.rebuilds(), 2);
  // The same snapshot version again: nothing.
  EXPECT_FALSE(model.Reconcile(Snapshot(1, {Piece(kBg, 1, bg), Piece(kA, 2, a1)}), &sink));
  // A new snapshot: the background unchanged (same scene version), A changed, B new.
  sink.log.clear();
  ASSERT_TRUE(
      model.Reconcile(Snapshot(2, {Piece(kBg, 1, bg), Piece(kA, 5, a2), Piece(kB, 4, b1)}), &sink));
  EXPECT_THAT(sink.log, ElementsAre("set 2", "set 3"));  // A keeps its overlay key
  EXPECT_EQ(sink.pieces.at(2), a2.get());
  EXPECT_EQ(model.rebuilds(), 4);
  EXPECT_EQ(model.num_drawn(), 3u);
  // A gone from the snapshot, B without coloured geometry: both removed; the background stays.
  sink.log.clear();
  ASSERT_TRUE(model.Reconcile(Snapshot(3, {Piece(kBg, 1, bg), Piece(kB, 6, nullptr)}), &sink));
  EXPECT_THAT(sink.log, ElementsAre("remove 3", "remove 2"));
  EXPECT_EQ(model.num_drawn(), 1u);
  EXPECT_EQ(sink.pieces.size(), 1u);
  EXPECT_EQ(model.rebuilds(), 4);
  EXPECT_EQ(model.world()->version, 3u);
}

TEST(OverlayModelTest, APieceTheOverlayRefusesIsCountedAndKeepsWhatItHad) {
  OverlayModel model;
  RecordingSink sink;
  const auto a1 = Mesh(), bad = Mesh(), a3 = Mesh();
  ASSERT_TRUE(model.Reconcile(Snapshot(1, {Piece(kA, 1, a1)}), &sink));
  sink.refuse.insert(bad.get());
  ASSERT_TRUE(model.Reconcile(Snapshot(2, {Piece(kA, 2, bad)}), &sink));
  EXPECT_EQ(model.piece_errors(), 1);
  EXPECT_EQ(model.rebuilds(), 1);
  EXPECT_EQ(sink.pieces.at(1), a1.get());  // the overlay keeps the old piece
  uint64_t key = 0, version = 0;
  ASSERT_TRUE(model.Drawn(kA, &key, &version));
  EXPECT_EQ(key, 1u);
  EXPECT_EQ(version, 1u);  // still the version drawn: tried again at the next snapshot
  ASSERT_TRUE(model.Reconcile(Snapshot(3, {Piece(kA, 3, a3)}), &sink));
  EXPECT_EQ(sink.pieces.at(1), a3.get());
  EXPECT_EQ(model.piece_errors(), 1);
  EXPECT_EQ(model.rebuilds(), 2);
}

TEST(OverlayModelTest, LaptopTouchesThroughThePlacement) {
  // A floor: two triangles of the world plane z = 0 over [-1, 1]^2.
  haptic::TriangleMesh floor;
  floor.vertices = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  floor.triangles = {{0, 1, 2}, {0, 2, 3}};
  const auto model = haptic::CollisionModel::FromMesh(floor, "floor");
  haptic::BoxProbe probe(Vec3(0.1, 0.1, 0.1));  // half height 0.05 m
  // world_from_robot: the robot frame 1 m above the world's, turned 90 deg about x (robot y is
  // world z); the held object 0.02 m along the tool's y.
  const Rigid3d world_from_robot(Eigen::Matrix3d(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX())),
                                 Vec3(0, 0, 1));
  const Vec3 tool_t_object(0, 0.02, 0);
  auto at = [&](double robot_y) {
    return LaptopTouches(&probe, *model, world_from_robot,
                         Rigid3d(Eigen::Matrix3d::Identity(), Vec3(0.1, robot_y, 0)),
                         tool_t_object);
  };
  // World z of the centre = 1 + robot_y + 0.02: touches when it is <= 0.05.
  EXPECT_TRUE(at(-0.99));   // z = 0.03: the box reaches 0.02 m below the floor
  EXPECT_FALSE(at(-0.90));  // z = 0.12: 0.07 m above it
}

}  // namespace
}  // namespace tp::station
