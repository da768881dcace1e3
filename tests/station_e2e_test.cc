// End to end (issue 8, part 5): a remote acquisition node (tp_acquire, all three triples, replaying
// the rendered docking scene at its frame rate) and a local station, on loopback DDS, in a
// test-unique domain and partition. Checks:
//   1. the station's scene model covers the ground-truth surface: of the surface the three
//   reference
//      cameras see inside the station's workspace (their rendered depth, frame 0), the fraction
//      with a received point within 5 mm (measured 0.955; bound 0.95, see below);
//   2. the simulated user docks the laptop against the collision model the station built from the
//      received points, with contact in each phase the cameras can see (see below), and the laptop
//      ends inside the slot;
//   3. no fault latched in the haptic controller.
// The dataset (10 frames, ~20 s to render on 2 cores) is rendered once into the build folder.
//
// What no camera sees cannot be felt: the slot's back wall (inner face y = 0.18 m) is hidden from
// all seven cameras (they look down into the 35 mm opening from 1 m; the slot floor is visible only
// to about 7 cm deep), so the received model has no back wall and the "touch_back" phase ends with
// the laptop at the hand's target (y = 0.09 m) instead of against the wall (y = 0.07 m), with only
// the slot's drag. The test asserts that, as measured, rather than a force there.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <unordered_set>

#include "core/json.h"
#include "core/subprocess.h"
#include "core/test_support.h"
#include "datasets/dataset_io.h"
#include "haptic_ctrl/contact.h"
#include "local_station/station.h"

namespace tp::station {
namespace {

namespace fs = std::filesystem;
using Vec3 = Eigen::Vector3d;

// A child process with its output (both streams) in `log`; killed and reaped on destruction.
tp::Subprocess Child(const std::vector<std::string>& argv, const std::string& log) {
  tp::SubprocessOptions o;
  o.stdout_path = log;
  o.merge_stderr = true;
  return tp::Subprocess(argv, o);
}

std::string Dataset(const std::string& scene = "docking_remote", int frames = 10) {
  const fs::path root = fs::path(TP_E2E_DATA_DIR) / scene;
  if (!fs::exists(root / "dataset.yaml")) {
    fs::create_directories(TP_E2E_DATA_DIR);
    const std::string cmd = std::string(TP_SYNTH_BIN) + " --quiet --overwrite --frames " +
                            std::to_string(frames) + " --out " + TP_E2E_DATA_DIR + " " + scene +
                            " > " + TP_E2E_DATA_DIR + "/synth_" + scene + ".log 2>&1";
    EXPECT_EQ(tp::RunShell(cmd), 0) << cmd;
  }
  return root.string();
}

bool WaitFor(const std::function<bool()>& done, double timeout_s) {
  for (int i = 0; i < timeout_s * 20; ++i) {
    if (done()) return true;
    usleep(50000);
  }
  return done();
}

bool HasEvent(const StationReport& r, const std::string& text) {
  for (const std::string& e : r.node_events)
    if (e.find(text) != std::string::npos) return true;
  return false;
}

// Ground-truth surface points (world = station frame) seen by the depth cameras at `frame`,
// every `step`-th pixel, inside the box.
std::vector<Vec3> TruthSurface(const std::string& dataset, int64_t frame, int step,
                               const SceneModelOptions& box) {
  DatasetReader reader(dataset);
  DatasetReadOptions ro;
  ro.images = false;
  ro.depth = true;
  FrameSet fs_;
  reader.Read(frame, ro, &fs_);
  std::vector<Vec3> out;
  for (const Frame& f : fs_.frames) {
    if (f.depth.empty()) continue;
    const RigCamera& rc = reader.rig().camera(f.camera);
    for (int y = 0; y < f.depth.rows; y += step)
      for (int x = 0; x < f.depth.cols; x += step) {
        const float d = f.depth.at<float>(y, x);
        if (!(d > 0) || !std::isfinite(d)) continue;
        const Vec3 p = rc.world_from_cam * rc.camera.UnprojectDepth(Eigen::Vector2d(x, y), d);
        const Eigen::Array3f q = p.cast<float>().array();
        if ((q < box.workspace_min.array()).any() || (q > box.workspace_max.array()).any())
          continue;
        out.push_back(p);
      }
  }
  return out;
}

// Fraction of `query` points with a point of `cloud` within `radius` (grid of cells of side
// radius); the query points without one go to *missed when given.
double FractionWithin(const std::vector<Vec3>& query, const std::vector<Vec3>& cloud, double radius,
                      std::vector<Vec3>* missed = nullptr) {
  std::unordered_multimap<uint64_t, Vec3> grid;
  auto key = [&](const Vec3& p, int dx, int dy, int dz) {
    const int64_t x = static_cast<int64_t>(std::floor(p.x() / radius)) + dx,
                  y = static_cast<int64_t>(std::floor(p.y() / radius)) + dy,
                  z = static_cast<int64_t>(std::floor(p.z() / radius)) + dz;
    return (static_cast<uint64_t>(x + (1 << 20)) << 42) |
           (static_cast<uint64_t>(y + (1 << 20)) << 21) | static_cast<uint64_t>(z + (1 << 20));
  };
  grid.reserve(cloud.size());
  for (const Vec3& p : cloud) grid.emplace(key(p, 0, 0, 0), p);
  int64_t hit = 0;
  for (const Vec3& q : query) {
    bool found = false;
    for (int dx = -1; dx <= 1 && !found; ++dx)
      for (int dy = -1; dy <= 1 && !found; ++dy)
        for (int dz = -1; dz <= 1 && !found; ++dz) {
          auto [b, e] = grid.equal_range(key(q, dx, dy, dz));
          for (auto it = b; it != e; ++it)
            if ((it->second - q).squaredNorm() <= radius * radius) {
              found = true;
              break;
            }
        }
    hit += found;
    if (!found && missed) missed->push_back(q);
  }
  return query.empty() ? 0 : static_cast<double>(hit) / query.size();
}

TEST(StationEndToEnd, NodeAndStationOnLoopbackDockTheLaptop) {
  const std::string dataset = Dataset();
  ASSERT_TRUE(fs::exists(fs::path(dataset) / "dataset.yaml"));
  const int domain = 100 + static_cast<int>(getpid() % 100);
  const std::string partition = "e2e_" + std::to_string(getpid());
  const std::string log =
      std::string(TP_E2E_DATA_DIR) + "/tp_acquire_" + std::to_string(getpid()) + ".log";
  tp::Subprocess node =
      Child({TP_ACQUIRE_BIN, "--dataset", dataset, "--publish", "--realtime", "--loop", "--quiet",
             "--domain", std::to_string(domain), "--partition", partition},
            log);
  ASSERT_TRUE(node.running());

  StationOptions so;
  so.site = LoadSite(DefaultSitePath());
  so.head_dataset = "none";
  so.name = "e2e";
  so.dds.domain_id = domain;
  so.dds.partition = partition;
  so.quiet = true;
  Station station(so);
  station.Start();
  ASSERT_TRUE(station.WaitForModel(3, 90.0)) << "no model from three backgrounds; node log " << log;
  station.StartHaptics();
  for (int i = 0; i < 600 && !station.HapticsDone(); ++i) usleep(100000);
  ASSERT_TRUE(station.HapticsDone());
  station.Stop();
  node.Terminate();
  const StationReport r = station.Report();
  std::printf("%s\n", DumpJson(station.ReportJson()).c_str());

  // 1. Coverage of the ground-truth surface (rendered depth of frame 0: the static scene).
  SceneSnapshot snap;
  ASSERT_TRUE(station.scene().SnapshotIfNewer(0, &snap));
  const std::vector<Vec3> truth = TruthSurface(dataset, 0, 2, station.options().scene);
  ASSERT_GT(truth.size(), 5000u);
  std::vector<Vec3> missed;
  const double coverage = FractionWithin(truth, snap.points, 0.005, &missed);
  {
    std::vector<Eigen::Vector3f> a, b;
    for (const Vec3& p : snap.points) a.push_back(p.cast<float>());
    for (const Vec3& p : missed) b.push_back(p.cast<float>());
    acq::WritePly(std::string(TP_E2E_DATA_DIR) + "/received.ply", a,
                  std::vector<acq::Rgb8>(a.size(), acq::Rgb8{200, 200, 200}));
    acq::WritePly(std::string(TP_E2E_DATA_DIR) + "/truth_missed.ply", b,
                  std::vector<acq::Rgb8>(b.size(), acq::Rgb8{255, 0, 0}));
  }
  // Accuracy: of the received background points inside the workspace (the static scene the
  // three backgrounds carry, computed by the nodes from the first frame set), the fraction within
  // 5 mm of the ground-truth surface of that frame. The regions (the moving arm and person, each
  // from its own later frame) are left out: frame 0's truth does not hold for them.
  std::vector<Vec3> background;
  for (const auto& [source, bg] : station.scene().backgrounds())
    for (const Eigen::Vector3f& p : bg.points) {
      if ((p.array() < so.scene.workspace_min.array()).any() ||
          (p.array() > so.scene.workspace_max.array()).any())
        continue;
      background.push_back(p.cast<double>());
    }
  ASSERT_GT(background.size(), 5000u);
  const std::vector<Vec3> truth_all = TruthSurface(dataset, 0, 1, so.scene);
  const double accuracy = FractionWithin(background, truth_all, 0.005);
  std::printf(
      "ground-truth surface within 5 mm of received points: %.4f (%zu truth points, %zu received); "
      "received background points within 5 mm of truth: %.4f (%zu points)\n",
      coverage, truth.size(), snap.points.size(), accuracy, background.size());
  // Measured 0.969 (30,446 points; the same in every run: each background is computed from frame
  // 0 in quality mode, and the codec is deterministic); the rest are stereo outliers at depth
  // edges. The bound 0.96 catches a station or a placement that moves the scene by a few mm
  // (the background raised by 4 mm in the scene model gives 0.85).
  EXPECT_GE(accuracy, 0.96);
  // Measured 0.9549-0.9550 (three runs, 2026-12-17; 0.929 before the quality mode's gap filling,
  // issue 15): the misses are the slot floor deeper than the partner cameras see, the dock's top
  // face seen at grazing angles and its side faces: acquisition's coverage, which the station keeps
  // whole (every received point is in the scene model). The bound is issue 14's target (95 %).
  EXPECT_GE(coverage, 0.95);

  // 2. Docking through the phases, on the model built from received points.
  ASSERT_EQ(r.phases.size(), so.site.user_path.size());  // one docking cycle
  auto ticks = [&](const std::string& phase, haptic::Region g) {
    for (size_t i = 0; i < r.phases.size(); ++i)
      if (r.phases[i] == phase) return r.phase_region_ticks[i][static_cast<int>(g)];
    return -1;
  };
  auto contact = [&](const std::string& phase) {
    for (size_t i = 0; i < r.phases.size(); ++i)
      if (r.phases[i] == phase) return r.phase_contact_ticks[i];
    return -1;
  };
  EXPECT_EQ(contact("approach"), 0);       // free space
  EXPECT_GT(contact("touch_front"), 100);  // the front face is felt
  EXPECT_GT(ticks("touch_front", haptic::Region::kFrontBack), 100);
  EXPECT_GT(contact("slide_face"), 1000);  // pressing while sliding (2 s)
  EXPECT_GT(contact("align_slot"), 500);
  EXPECT_GT(
      ticks("slide_in", haptic::Region::kInside) + ticks("slide_in", haptic::Region::kInsideBottom),
      500);
  EXPECT_GT(ticks("touch_back", haptic::Region::kInside), 1000);  // in the slot at the end
  // Where touch_back ends (the cycle then withdraws to the start).
  size_t back = 0;
  while (back < r.phases.size() && r.phases[back] != "touch_back") ++back;
  ASSERT_LT(back, r.phases.size());
  const Vec3 docked = r.phase_end_x_in_world[back];
  EXPECT_NEAR(docked.x(), 0.0, 0.01);
  EXPECT_NEAR(docked.z(), 0.7875, 0.004);  // between floor and ceiling
  EXPECT_GT(docked.y(), 0.0);              // deep in the slot
  EXPECT_EQ(station.ReportJson()["haptics"]["docking_outcome"], "docked");
  // 3. No fault.
  EXPECT_EQ(r.faults, haptic::kFaultNone) << haptic::FaultNames(r.faults);
  EXPECT_GE(r.models_built, 2);
  EXPECT_EQ(r.model_rejected, 0);
  EXPECT_EQ(r.transport_rejected, 0);
}

// Bad input: the remote node dies mid-session (SIGKILL: no orderly goodbye). The station notices
// (the node's 1 s DDS lease), keeps the last model and says so; the haptic loop runs on without a
// fault; when the node is started again the station reconnects and new regions arrive.
TEST(StationEndToEnd, NodeDeathKeepsTheModelAndTheStationReconnects) {
  const std::string dataset = Dataset();
  const int domain = 100 + static_cast<int>((getpid() + 50) % 100);
  const std::string partition = "e2e_death_" + std::to_string(getpid());
  auto start = [&](const std::string& tag) {
    return std::make_unique<tp::Subprocess>(
        Child(std::vector<std::string>{TP_ACQUIRE_BIN, "--dataset", dataset, "--triples", "t1",
                                       "--publish", "--realtime", "--loop", "--quiet", "--domain",
                                       std::to_string(domain), "--partition", partition},
              std::string(TP_E2E_DATA_DIR) + "/tp_acquire_death_" + tag + "_" +
                  std::to_string(getpid()) + ".log"));
  };
  auto node = start("first");
  StationOptions so;
  so.site = LoadSite(DefaultSitePath());
  so.head_dataset = "none";
  so.name = "death";
  so.dds.domain_id = domain;
  so.dds.partition = partition;
  so.quiet = true;
  so.docking_user = false;  // the user holds the laptop still in front of the dock
  so.haptic_seconds = 120;  // until Stop()
  Station station(so);
  station.Start();
  ASSERT_TRUE(station.WaitForModel(1, 90.0));
  station.StartHaptics();
  ASSERT_TRUE(WaitFor([&] { return station.Report().regions_received > 0; }, 30.0));
  node->Kill();  // a crash: SIGKILL, no clean-up in the node
  ASSERT_TRUE(
      WaitFor([&] { return HasEvent(station.Report(), "t1 lost: keeping the last model"); }, 15.0));
  const StationReport dead = station.Report();
  EXPECT_FALSE(dead.nodes_alive.at("t1"));
  EXPECT_EQ(station.scene().num_backgrounds(), 1);  // the model is kept
  EXPECT_FALSE(station.LastModelMesh().triangles.empty());
  EXPECT_EQ(dead.faults, haptic::kFaultNone);
  node = start("second");
  ASSERT_TRUE(WaitFor([&] { return HasEvent(station.Report(), "t1 back: reconnected"); }, 60.0));
  ASSERT_TRUE(
      WaitFor([&] { return station.Report().regions_received > dead.regions_received; }, 60.0));
  station.Stop();
  node->Terminate();
  const StationReport r = station.Report();
  EXPECT_TRUE(r.nodes_alive.at("t1"));
  EXPECT_EQ(r.faults, haptic::kFaultNone) << haptic::FaultNames(r.faults);
  EXPECT_GT(r.loop.ticks, 1000);  // the loop ran through the outage
}

// Several stations at once, fed by tp_replay (a recorded dataset played into the cluster from a
// seek position, looping): both receive the same remote model (the same three backgrounds, point
// for point) and each builds its own collision model. Also tp_replay's exit codes.
TEST(StationEndToEnd, TwoStationsShareTheModelPlayedByTpReplay) {
  const std::string dataset = Dataset();
  const std::string replay = TP_REPLAY_BIN;
  EXPECT_EQ(tp::RunShell(replay + " --help > /dev/null"), 0);
  EXPECT_EQ(tp::RunShell(replay + " --quiet > /dev/null 2>&1"), 2);  // no --dataset
  EXPECT_EQ(tp::RunShell(replay + " --quiet --dataset " + dataset + " --start 20 > /dev/null 2>&1"),
            3);  // past the end
  const int domain = 100 + static_cast<int>((getpid() + 75) % 100);
  const std::string partition = "e2e_two_" + std::to_string(getpid());
  tp::Subprocess node =
      Child({replay, "--dataset", dataset, "--start", "0", "--loop", "--quiet", "--domain",
             std::to_string(domain), "--partition", partition},
            std::string(TP_E2E_DATA_DIR) + "/tp_replay_" + std::to_string(getpid()) + ".log");
  ASSERT_TRUE(node.running());
  StationOptions so;
  so.site = LoadSite(DefaultSitePath());
  so.head_dataset = "none";
  so.dds.domain_id = domain;
  so.dds.partition = partition;
  so.quiet = true;
  so.haptics = false;
  so.name = "user_a";
  Station a(so);
  so.name = "user_b";
  Station b(so);
  a.Start();
  b.Start();
  ASSERT_TRUE(a.WaitForModel(3, 90.0));
  ASSERT_TRUE(b.WaitForModel(3, 90.0));
  ASSERT_TRUE(WaitFor(
      [&] { return a.Report().regions_received > 10 && b.Report().regions_received > 10; }, 60.0));
  a.Stop();
  b.Stop();
  node.Terminate();
  // Point for point: each source's background at the two stations has the same points and
  // colours, bit for bit (the codec is deterministic, and both decode the same samples).
  const auto ba = a.scene().backgrounds(), bb = b.scene().backgrounds();
  ASSERT_EQ(ba.size(), 3u);
  ASSERT_EQ(bb.size(), 3u);
  for (const auto& [source, pa] : ba) {
    ASSERT_TRUE(bb.count(source)) << source;
    const acq::PointRegion& pb = bb.at(source);
    EXPECT_GT(pa.num_points(), 10000) << source;
    ASSERT_EQ(pa.num_points(), pb.num_points()) << source;
    int differ = 0;
    for (int i = 0; i < pa.num_points(); ++i)
      differ += pa.points[i] != pb.points[i] || pa.colors[i] != pb.colors[i];
    EXPECT_EQ(differ, 0) << source << ": " << differ << " of " << pa.num_points()
                         << " points differ between the stations";
    EXPECT_EQ(pa.frame_index, pb.frame_index) << source;
  }
  EXPECT_GT(a.Report().models_built, 0);
  EXPECT_GT(b.Report().models_built, 0);
  EXPECT_EQ(a.Report().model_rejected + a.Report().transport_rejected, 0);
}

// Bad input: a corrupt head-camera frame is skipped and counted; the vision loop goes on.
TEST(StationEndToEnd, CorruptHeadCameraFrameIsSkippedAndCounted) {
  const std::string head = Dataset("headcam_docking", 12);
  const fs::path copy = fs::path(TP_E2E_DATA_DIR) / ("headcam_corrupt_" + std::to_string(getpid()));
  fs::remove_all(copy);
  fs::copy(head, copy, fs::copy_options::recursive);
  DatasetReader reader(copy.string());
  const std::string bad = reader.ImagePath(reader.rig().camera(CameraId{0}).name, 5);
  {
    std::ofstream f(bad, std::ios::binary | std::ios::trunc);
    f << "not a png";
  }
  StationOptions so;
  so.site = LoadSite(DefaultSitePath());
  so.name = "corrupt";
  so.dds.domain_id = 100 + static_cast<int>((getpid() + 25) % 100);
  so.dds.partition = "e2e_corrupt_" + std::to_string(getpid());
  so.quiet = true;
  so.haptics = false;
  so.head_dataset = copy.string();
  so.head_realtime = false;
  so.head_loop = false;
  Station station(so);
  station.Start();
  ASSERT_TRUE(WaitFor(
      [&] {
        const StationReport r = station.Report();
        return r.vision_frames + r.vision_skipped >= 12;
      },
      60.0));
  station.Stop();
  const StationReport r = station.Report();
  EXPECT_EQ(r.vision_skipped, 1);
  EXPECT_EQ(r.vision_frames, 11);
  EXPECT_NE(r.vision_last_skip.find("000005"), std::string::npos) << r.vision_last_skip;
  EXPECT_GE(r.vision_tracked, 9);
  fs::remove_all(copy);
}

// Bad options name the field (no DDS, no thread: Check only).
TEST(StationOptionsTest, BadOptionsNameTheField) {
  StationOptions base;
  base.site = LoadSite(DefaultSitePath());
  base.head_dataset = "none";
  StationOptions o = base;
  EXPECT_NO_THROW(o.Check());
  o.haptic_seconds = -1;
  EXPECT_THAT(tp::InputErrorMessage([&] { o.Check(); }),
              ::testing::HasSubstr("StationOptions.haptic_seconds must be >= 0, got -1"));
  o = base;
  o.voxel_m = 0.5;
  EXPECT_THAT(tp::InputErrorMessage([&] { o.Check(); }),
              ::testing::HasSubstr("StationOptions.voxel_m must be in [0.001, 0.1] m"));
  o = base;
  o.min_points_per_voxel = 0;
  EXPECT_THAT(tp::InputErrorMessage([&] { o.Check(); }),
              ::testing::HasSubstr("StationOptions.min_points_per_voxel must be >= 1"));
}

}  // namespace
}  // namespace tp::station
