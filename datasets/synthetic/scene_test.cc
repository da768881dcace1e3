#include "datasets/synthetic/scene.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/check.h"

namespace tp {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// Composition of float-free double transforms: only rounding error is expected.
constexpr double kPoseTol = 1e-12;

std::string Scenes(const std::string& name) {
  return std::string(TP_SCENES_DIR) + "/" + name + ".yaml";
}

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseScene(yaml, "bad_scene.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

const char* kMinimal = R"(
name: minimal
fps: 10
num_frames: 2
)";

TEST(SceneTest, BuiltinScenesLoad) {
  const Scene remote = LoadScene(Scenes("docking_remote"));
  EXPECT_EQ(remote.cameras.size(), 7u);
  EXPECT_EQ(remote.triples.size(), 3u);
  const Rig rig = remote.MakeRig();
  EXPECT_EQ(rig.num_cameras(), 7);
  EXPECT_EQ(rig.triples().size(), 3u);
  // L-shaped triples: partner 0 lies beside the reference (horizontal), partner 1 above it
  // (vertical).
  for (const Triple& t : rig.triples()) {
    const Eigen::Vector3d c = rig.camera(t.reference).center_in_world();
    const Eigen::Vector3d h = rig.camera(t.partners[0]).center_in_world() - c;
    const Eigen::Vector3d v = rig.camera(t.partners[1]).center_in_world() - c;
    EXPECT_NEAR(h.z(), 0.0, 1e-9) << t.name;
    EXPECT_GT(h.head<2>().norm(), 0.15) << t.name;
    EXPECT_NEAR(v.head<2>().norm(), 0.0, 1e-9) << t.name;
    EXPECT_NEAR(v.z(), 0.15, 1e-9) << t.name;
  }
  EXPECT_TRUE(remote.IsDynamic("arm"));
  EXPECT_FALSE(remote.IsDynamic("world"));

  const Scene head = LoadScene(Scenes("headcam_docking"));
  EXPECT_EQ(head.markers.size(), 4u);
  EXPECT_EQ(head.markers[0].color, "green");
  const Scene cube = LoadScene(Scenes("headcam_cube"));
  EXPECT_EQ(cube.markers.size(), 5u);
}

TEST(SceneTest, TransformChainsCompose) {
  const Scene head = LoadScene(Scenes("headcam_docking"));
  for (double t : {0.0, 1.3, 7.9}) {
    const Rigid3d direct = head.StreamPose("hmd_from_fiducials", t);
    const Rigid3d chained = head.StreamPose("robot_from_hmd", t).Inverse() *
                            head.StreamPose("robot_from_tool", t) *
                            head.StreamPose("tool_from_fiducials", t);
    EXPECT_LT((direct.ToMatrix4() - chained.ToMatrix4()).cwiseAbs().maxCoeff(), kPoseTol)
        << "t=" << t;
  }
}

TEST(SceneTest, LookAtAimsTheOpticalAxisAtTheTarget) {
  const Scene head = LoadScene(Scenes("headcam_docking"));
  const Motion& m = head.frame("hmd").motion;
  for (double t : {0.0, 2.5, 5.0}) {
    const Eigen::Vector3d aim_in_world = head.WorldFrom("fiducials", t) * m.TargetOffset(t);
    const Eigen::Vector3d aim_in_cam = head.WorldFrom("hmd", t).Inverse() * aim_in_world;
    EXPECT_NEAR(aim_in_cam.x() / aim_in_cam.z(), 0.0, 1e-12);
    EXPECT_NEAR(aim_in_cam.y() / aim_in_cam.z(), 0.0, 1e-12);
    EXPECT_GT(aim_in_cam.z(), 0.2);
  }
}

TEST(SceneTest, KeyframesHitTheirKeysAndHoldOutside) {
  const Scene remote = LoadScene(Scenes("docking_remote"));
  const Motion& m = remote.frame("arm").motion;
  ASSERT_EQ(m.type, Motion::Type::kKeyframes);
  for (const Keyframe& k : m.keys) {
    EXPECT_LT((remote.WorldFrom("arm", k.t).translation - k.pose.translation).norm(), kPoseTol);
  }
  EXPECT_LT((remote.WorldFrom("arm", -5).translation - m.keys.front().pose.translation).norm(),
            kPoseTol);
  EXPECT_LT((remote.WorldFrom("arm", 99).translation - m.keys.back().pose.translation).norm(),
            kPoseTol);
}

TEST(SceneTest, BoxMeshIsClosedWithOutwardNormals) {
  const Mesh box = MakeBox(Eigen::Vector3d(0.2, 0.4, 0.6));
  ASSERT_EQ(box.triangles.size(), 12u);
  double volume = 0;  // divergence theorem: sum of signed tetrahedra from the origin
  for (const auto& t : box.triangles) {
    const Eigen::Vector3d a = box.vertices[t[0]].cast<double>(),
                          b = box.vertices[t[1]].cast<double>(),
                          c = box.vertices[t[2]].cast<double>();
    volume += a.dot(b.cross(c)) / 6.0;
  }
  EXPECT_NEAR(volume, 0.2 * 0.4 * 0.6, 1e-6);  // float vertices: ~1e-7 relative
}

TEST(SceneTest, ErrorsNameTheFileAndField) {
  EXPECT_THAT(ErrorOf("fps: 10\nnum_frames: 2\n"),
              AllOf(HasSubstr("bad_scene.yaml"), HasSubstr("'name'")));
  EXPECT_THAT(ErrorOf("name: x\nfps: -1\nnum_frames: 2\n"),
              AllOf(HasSubstr("bad_scene.yaml"), HasSubstr("fps")));
  EXPECT_THAT(
      ErrorOf(std::string(kMinimal) + "objects:\n  - {name: a, id: 1, shape: sphere}\n"),
      AllOf(HasSubstr("bad_scene.yaml"), HasSubstr("objects[0].shape"), HasSubstr("sphere")));
  EXPECT_THAT(
      ErrorOf(std::string(kMinimal) + "objects:\n  - {name: a, id: 1, shape: box, size: [1, 2]}\n"),
      AllOf(HasSubstr("objects[0].size"), HasSubstr("expected 1x3")));
  EXPECT_THAT(ErrorOf(std::string(kMinimal) +
                      "objects:\n  - {name: a, id: 1, shape: box, size: [1, 1, 1]}\n"
                      "  - {name: b, id: 1, shape: box, size: [1, 1, 1]}\n"),
              AllOf(HasSubstr("objects[1].id"), HasSubstr("used twice")));
  EXPECT_THAT(ErrorOf(std::string(kMinimal) + "frames:\n  - {name: f, parent: nowhere}\n"),
              AllOf(HasSubstr("frame 'f'"), HasSubstr("unknown parent 'nowhere'")));
  EXPECT_THAT(ErrorOf(std::string(kMinimal) +
                      "objects:\n  - {name: a, id: 1, frame: g, shape: box, size: [1, 1, 1]}\n"),
              AllOf(HasSubstr("object 'a'"), HasSubstr("unknown frame 'g'")));
  EXPECT_THAT(ErrorOf(std::string(kMinimal) + "pose_streams: [cam_to_world]\n"),
              HasSubstr("a_from_b"));
  EXPECT_THAT(ErrorOf(std::string(kMinimal) +
                      "cameras:\n  - {name: c0, width: 64, height: 48, fx: -5, fy: 50}\n"),
              AllOf(HasSubstr("bad_scene.yaml"), HasSubstr("c0")));
  EXPECT_THAT(ErrorOf(std::string(kMinimal) +
                      "cameras:\n  - {name: c0, width: 64, height: 48, fx: 50, fy: 50}\n"
                      "triples:\n  - {name: t0, reference: c0, partners: [c1, c2]}\n"),
              AllOf(HasSubstr("t0"), HasSubstr("c1")));
  EXPECT_THAT(ErrorOf(std::string(kMinimal) +
                      "objects:\n  - {name: a, id: 1, shape: box, size: [1, 1, 1],\n"
                      "     texture: {type: plaid}}\n"),
              AllOf(HasSubstr("objects[0].texture.type"), HasSubstr("plaid")));
  EXPECT_THAT(ErrorOf(std::string(kMinimal) +
                      "objects:\n  - {name: d, id: 1, shape: dock, outer: [0.3, 0.3, 0.1],\n"
                      "     slot: [0.4, 0.02]}\n"),
              AllOf(HasSubstr("objects[0]"), HasSubstr("does not fit")));
  EXPECT_THAT(
      ErrorOf(std::string(kMinimal) +
              "frames:\n  - {name: f, pose: {matrix: [1, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0]}}\n"),
      AllOf(HasSubstr("frames[0].pose.matrix"), HasSubstr("orthonormal")));
  try {
    LoadScene("/nonexistent/scene.yaml");
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/scene.yaml"));
  }
}

}  // namespace
}  // namespace tp
