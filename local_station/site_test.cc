#include "local_station/site.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "core/check.h"
#include "core/yaml.h"
#include "datasets/synthetic/scene.h"
#include "haptic_ctrl/collision_model.h"
#include "local_station/session_plan.h"
#include "local_station/station.h"
#include "sim/docking_scenario.h"

namespace tp::station {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string ShippedText() { return ReadTextFile(DefaultSitePath()); }
std::string ShippedDir() { return fs::path(DefaultSitePath()).parent_path().string(); }

// The shipped text with one line replaced (the line containing `key`), parsed.
SiteConfig ParseWith(const std::string& key, const std::string& replacement) {
  std::string t = ShippedText();
  const size_t a = t.find(key);
  EXPECT_NE(a, std::string::npos) << key;
  const size_t line = t.rfind('\n', a) + 1;
  const size_t end = t.find('\n', a);
  t = t.substr(0, line) + replacement + t.substr(end);
  return ParseSite(t, "edited_site.yaml", ShippedDir());
}

std::string ErrorOf(const std::string& key, const std::string& replacement) {
  try {
    ParseWith(key, replacement);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(SiteTest, ShippedDockingSiteLoadsWithThePlacementOfTheSimulations) {
  const SiteConfig s = LoadSite(DefaultSitePath());
  EXPECT_EQ(s.name, "docking");
  // One placement: the site's is the one the haptic simulations without a site use
  // (sim::RobotFromStation), to rounding of rpy_deg -90 (1e-12).
  const Rigid3d sim = sim::RobotFromStation();
  EXPECT_LT((s.robot_from_world.translation - sim.translation).norm(), 1e-12);
  EXPECT_LT((s.robot_from_world.RotationMatrix() - sim.RotationMatrix()).norm(), 1e-12);
  // The simulated user's cycle starts where the simulations' docking path starts, and its first
  // six waypoints are that path (the cycle then withdraws to the start).
  EXPECT_LT((s.user_start - sim::DockingStartInStation()).norm(), 1e-12);
  const auto path = sim::DockingPathInStation();
  ASSERT_GE(s.user_path.size(), path.size());
  for (size_t i = 0; i < path.size(); ++i) {
    EXPECT_LT((s.user_path[i].to_in_world - path[i].target_in_robot).norm(), 1e-12) << i;
    EXPECT_EQ(s.user_path[i].seconds, path[i].duration) << i;
    EXPECT_EQ(s.user_path[i].phase, path[i].phase) << i;
  }
  EXPECT_LT((s.user_path.back().to_in_world - s.user_start).norm(), 1e-12)
      << "the cycle must end where it starts (the session repeats it)";
  // The hand-eye file's mounting and the fiducial rectangle (0.17 x 0.12 m).
  EXPECT_LT((s.tool_from_fiducials.translation - Eigen::Vector3d(0, 0, 0.04)).norm(), 1e-12);
  EXPECT_NEAR((s.fiducial_centers[1] - s.fiducial_centers[0]).norm(), 0.17, 1e-12);
  EXPECT_NEAR((s.fiducial_centers[2] - s.fiducial_centers[1]).norm(), 0.12, 1e-12);
  EXPECT_TRUE(fs::exists(s.contact_config));
  EXPECT_TRUE(fs::exists(s.compensation));
  EXPECT_EQ(s.docked_axis, 1);
  // The user waits for the laptop (sim::UserHandConfig; docking_scenario_test replays why).
  EXPECT_EQ(s.user_lead_slow, 0.03);
  EXPECT_EQ(s.user_lead_stop, 0.05);
  EXPECT_EQ(s.user_give_up_after, 6.0);
  EXPECT_EQ(s.user_wiggle_m, 0.003);
}

TEST(SiteTest, MissingPlacementIsRefusedNamingTheField) {
  const std::string e = ErrorOf("robot_from_world:", "");
  EXPECT_THAT(e, HasSubstr("edited_site.yaml"));
  EXPECT_THAT(e, HasSubstr("robot_from_world"));
}

TEST(SiteTest, BadFieldsAreRefusedNamingFileAndField) {
  EXPECT_THAT(ErrorOf("format:", "format: tp_site/9"), HasSubstr("unknown format 'tp_site/9'"));
  EXPECT_THAT(ErrorOf("robot_from_world:", "robot_from_world: {}"),
              HasSubstr("robot_from_world: needs translation/rpy_deg or matrix"));
  EXPECT_THAT(ErrorOf("workspace:", "workspace: {min: [0, 0, 1], max: [1, 1, 0.5]}"),
              HasSubstr("workspace: min must be below max"));
  EXPECT_THAT(ErrorOf("contact:", "contact: nowhere.yaml"),
              HasSubstr("contact: " + ShippedDir() + "/nowhere.yaml does not exist"));
  EXPECT_THAT(ErrorOf("type: simulated_wam", "  type: phantom"),
              HasSubstr("device.type: unknown device 'phantom'"));
  EXPECT_THAT(ErrorOf("fiducials: [[", "  fiducials: [[-0.085, -0.06, 0], [0.085, -0.06, 0]]"),
              HasSubstr("target.fiducials: needs the 4 fiducial centres, got 2"));
  EXPECT_THAT(ErrorOf("fiducials: [[",
                      "  fiducials: [[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], "
                      "[0.03, 0.1, 0]]"),
              HasSubstr("target.fiducials"));
  EXPECT_THAT(ErrorOf("phase: approach", "    - {to: [0.1, -0.2, 0.86], s: 0, phase: approach}"),
              HasSubstr("simulated_user.waypoints[0].s: must be > 0 s, got 0"));
  EXPECT_THAT(ErrorOf("docked_when:", "  docked_when: {axis: w, above: 0}"),
              HasSubstr("simulated_user.docked_when.axis: x, y or z, got 'w'"));
  EXPECT_THAT(ErrorOf("head_camera:", "head_camera: {source: webcam}"),
              HasSubstr("head_camera.source: 'dataset' or 'none', got 'webcam'"));
  EXPECT_THAT(ErrorOf("waits_for_tool:",
                      "  waits_for_tool: {lead_slow: 0.05, lead_stop: 0.03, give_up_after: 6}"),
              HasSubstr("simulated_user.waits_for_tool.lead_stop: must be > lead_slow"));
  EXPECT_THAT(ErrorOf("waits_for_tool:", "  waits_for_tool: {lead_slow: 0.03, lead_stop: 0.05}"),
              HasSubstr("give_up_after"));
  EXPECT_THROW(LoadSite("/nonexistent/site.yaml"), InputError);
}

TEST(SiteTest, HandEyeFileWithoutTheTransformIsRefused) {
  const fs::path dir = fs::temp_directory_path() / "tp_site_test_he";
  fs::create_directories(dir);
  WriteTextFile((dir / "he.yaml").string(), "fiducials_from_tool: [1,0,0,0, 0,1,0,0, 0,0,1,0]\n");
  std::string e;
  try {
    ParseWith("hand_eye:", "hand_eye: " + (dir / "he.yaml").string());
  } catch (const InputError& x) {
    e = x.what();
  }
  EXPECT_THAT(e, HasSubstr("tool_from_fiducials"));
  fs::remove_all(dir);
}

TEST(SiteTest, StationRefusesOptionsWithoutASite) {
  StationOptions o;
  try {
    o.Check();
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("StationOptions.site: no site"));
  }
  // A site whose head dataset is not rendered: the error says how to render it.
  o.site = LoadSite(DefaultSitePath());
  o.site.head_dataset = "/nonexistent/headcam_session";
  try {
    o.Check();
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("head_camera.dataset: /nonexistent/headcam_session"));
    EXPECT_THAT(e.what(), HasSubstr("--write-head-scene"));
  }
  o.head_dataset = "none";
  EXPECT_NO_THROW(o.Check());
  // The injected user-state delay: [0, 1] s.
  for (double bad : {-0.001, 1.5, std::nan("")}) {
    o.user_state_delay_s = bad;
    try {
      o.Check();
      FAIL() << "no error for " << bad;
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr("StationOptions.user_state_delay_s must be in [0, 1] s"));
    }
  }
  o.user_state_delay_s = 0.05;
  EXPECT_NO_THROW(o.Check());
}

// The second user's site (the demo's shared task, issue 19 part 4). Known answers from the two
// shipped site files and the true dock: the task is a path (nothing judged, no docked_when), no
// head camera, a placement other than the first site's; its laptop, held in front of the slot
// (hold_block), lies under the first user's laptop where that one comes down the face (its
// align_slot phase starts at the first site's slide_face end: x = 0, hand at y = -0.195, z = 0.86):
// their footprints overlap in x and y, its top is at most level with the first laptop's bottom
// there and above the slot's top (z = 0.805, so the first laptop is stopped before the slot); and
// at each of its waypoints it is clear of the true dock (no overlapping triangle).
TEST(SiteTest, SecondUserBlocksTheSlotUnderTheFirstUsersPathClearOfTheDock) {
  const SiteConfig a = LoadSite(DefaultSitePath());
  const SiteConfig b = LoadSite(ShippedDir() + "/docking_site_b.yaml");
  EXPECT_EQ(b.name, "docking_b");
  EXPECT_FALSE(b.user_docks);
  EXPECT_TRUE(a.user_docks);
  EXPECT_EQ(b.head_source, "none");
  EXPECT_GT((b.robot_from_world.translation - a.robot_from_world.translation).norm(), 0.05);
  EXPECT_EQ(b.object_size, a.object_size);
  // Contact with each other at Table 2's L level on both sides (the same gains: equal and
  // opposite).
  EXPECT_EQ(a.other_user_stiffness, 500.0);
  EXPECT_EQ(a.other_user_damping, 2.0);
  EXPECT_EQ(b.other_user_stiffness, a.other_user_stiffness);
  EXPECT_EQ(b.other_user_damping, a.other_user_damping);
  EXPECT_THAT(ErrorOf("other_users:", "other_users: {stiffness: -1, damping: 5}"),
              HasSubstr("other_users.stiffness: must be > 0 N/m, got -1"));
  EXPECT_THAT(ErrorOf("other_users:", "other_users: {stiffness: 800, damping: -0.5}"),
              HasSubstr("other_users.damping: must be >= 0 N s/m"));
  const SiteConfig k800 = ParseWith("other_users:", "other_users: {stiffness: 800}");
  EXPECT_EQ(k800.other_user_stiffness, 800.0);
  EXPECT_EQ(k800.other_user_damping, 2.0);                               // the default
  EXPECT_EQ(ParseWith("other_users:", "").other_user_stiffness, 500.0);  // absent: Table 2's L
  const Eigen::Vector3d h = 0.5 * b.object_size;
  Eigen::Vector3d block = Eigen::Vector3d::Constant(NAN), a_align = block;
  for (const SiteWaypoint& w : b.user_path)
    if (w.phase == "hold_block") block = w.to_in_world;
  for (size_t i = 0; i + 1 < a.user_path.size(); ++i)
    if (a.user_path[i + 1].phase == "align_slot") a_align = a.user_path[i].to_in_world;
  ASSERT_TRUE(block.allFinite() && a_align.allFinite());
  for (int k = 0; k < 2; ++k)
    EXPECT_LT(std::abs(block[k] - a_align[k]), 2 * h[k]) << "footprints apart along axis " << k;
  EXPECT_LE(block.z() + h.z(), a_align.z() - h.z() + 1e-9);  // at most level with it
  EXPECT_GT(block.z() + h.z(), 0.805);
  const std::unique_ptr<haptic::CollisionModel> dock =
      haptic::CollisionModel::FromMesh(sim::DockMesh(b.user_scene, b.user_object), "dock");
  haptic::BoxProbe probe(b.object_size);
  for (const SiteWaypoint& w : b.user_path)
    EXPECT_FALSE(probe.Collides(*dock, w.to_in_world)) << w.phase;
  EXPECT_FALSE(probe.Collides(*dock, b.user_start));
  // task: only dock or path; docked_when only with dock.
  EXPECT_THAT(ErrorOf("docked_when:", "  task: carry"),
              HasSubstr("simulated_user.task: 'dock' or 'path', got 'carry'"));
  std::string t = ShippedText();
  t.replace(t.find("  start:"), 0, "  task: path\n");
  try {
    ParseSite(t, "edited_site.yaml", ShippedDir());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("simulated_user.docked_when: only for task 'dock'"));
  }
}

// The head-camera scene of the site: its tool frame follows the arm's simulated cycle, keyed at
// the scene's frame times, in the site's placement. Known answers: key 0 is where the arm starts
// (the start pose solved by SolveToolPosition: within 1 mm of the site's start); the laptop
// reaches the slot (world y > 0, the site's docked criterion) against the true dock; the tool's
// axes are the world's; the cycle ends within 2 cm of the start (hand impedance lag, 400 N/m).
TEST(SiteTest, HeadSessionSceneFollowsTheSimulatedArmInTheSitePlacement) {
  const SiteConfig site = LoadSite(DefaultSitePath());
  const std::string yaml = HeadSessionSceneYaml(site, DefaultHeadSessionTemplate());
  const Scene scene = ParseScene(yaml, "generated");
  double cycle = 0;
  for (const SiteWaypoint& w : site.user_path) cycle += w.seconds;
  EXPECT_EQ(scene.num_frames, static_cast<int>(std::floor(cycle * scene.fps)) + 1);
  const Rigid3d world_from_robot = site.robot_from_world.Inverse();
  auto laptop_in_world = [&](double t) {
    return world_from_robot * scene.Transform("robot", "tool", t).translation;
  };
  EXPECT_LT((laptop_in_world(0) - site.user_start).norm(), 1e-3);
  double max_y = -1;
  for (int f = 0; f < scene.num_frames; ++f)
    max_y = std::max(max_y, laptop_in_world(scene.TimeOfFrame(f)).y());
  EXPECT_GT(max_y, site.docked_above);
  EXPECT_LT(max_y, 0.08);  // the back wall stops it (centre at y = 0.07 in contact, + penetration)
  const Eigen::Matrix3d R = scene.Transform("robot", "tool", 3.0).RotationMatrix();
  EXPECT_LT((R - site.robot_from_world.RotationMatrix()).norm(), 1e-6);
  EXPECT_LT((laptop_in_world(cycle) - site.user_start).norm(), 0.02);
  // A template without the tool block is refused, naming it.
  const fs::path bad = fs::temp_directory_path() / "tp_site_test_template.yaml";
  WriteTextFile(bad.string(), ReadTextFile(std::string(TP_SCENES_DIR) + "/headcam_docking.yaml"));
  try {
    HeadSessionSceneYaml(site, bad.string());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no tool frame block"));
  }
  fs::remove(bad);
}

}  // namespace
}  // namespace tp::station
