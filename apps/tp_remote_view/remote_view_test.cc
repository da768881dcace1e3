// tp_remote_view (issue 19 part 3): the projection of two synthetic users against a hand
// derivation and against OpenCV's projectPoints (an independent implementation of the same camera
// model), and the tool end to end against two publishers on loopback DDS.
#include "apps/tp_remote_view/remote_view.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <thread>

#include "core/json.h"
#include "core/subprocess.h"
#include "core/test_support.h"
#include "datasets/dataset_io.h"
#include "datasets/synthetic/scene.h"
#include "transport/user_state.h"

namespace tp::remote_view {
namespace {

using transport::HeldShape;
using transport::UserStateSample;

// The hand values below are written to 10 decimals.
constexpr double kHandTolerancePx = 1e-9;
// Ours and OpenCV evaluate the same closed-form model in double precision; they agree to rounding.
// (The issue asks for 0.5 px; this is far inside it.)
constexpr double kPeerTolerancePx = 1e-6;
// The tool's JSON against the projection computed here: the same numbers through JSON, which
// writes doubles exactly (core/json.h); 0.5 px is the bound for "at the expected pixel".
constexpr double kToolTolerancePx = 0.5;

UserStateSample User(const std::string& id, const Eigen::Vector3d& center, double yaw,
                     const Eigen::Vector3d& half, const Eigen::Vector3d& head) {
  UserStateSample s;
  s.station_id = id;
  s.shape = HeldShape::kBox;
  s.box_half_extents = half;
  s.world_from_object =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())), center);
  s.world_from_head = LookAt(head, center, Eigen::Vector3d::UnitZ());
  s.status = transport::UserStatus::kHolding;
  return s;
}

// Two users near the dock of docking_remote.yaml, both in view of cam2.
UserStateSample UserA() {
  return User("station_a", Eigen::Vector3d(-0.10, -0.10, 0.90), 0.35,
              Eigen::Vector3d(0.165, 0.115, 0.01), Eigen::Vector3d(-0.10, -0.45, 1.05));
}
UserStateSample UserB() {
  return User("station_b", Eigen::Vector3d(0.18, -0.02, 0.95), -0.2,
              Eigen::Vector3d(0.10, 0.07, 0.02), Eigen::Vector3d(0.25, -0.40, 1.02));
}

TEST(RemoteViewProjection, BoxCornersMatchAHandProjection) {
  // Camera at the world origin looking along +z, no distortion: u = cx + fx X / Z, v = cy + fy Y /
  // Z.
  const PinholeCamera camera(640, 480, 500, 500, 320, 240);
  const Rigid3d world_from_cam;
  UserStateSample s;
  s.station_id = "hand";
  s.shape = HeldShape::kBox;
  s.box_half_extents = Eigen::Vector3d(0.05, 0.02, 0.01);
  s.world_from_object = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, -0.05, 1.0));
  s.world_from_head = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0.5));
  const ProjectedUser p = ProjectUser(s, true, camera, world_from_cam);
  // Corner 0 (-,-,-) = (0.05, -0.07, 0.99): u = 320 + 25/0.99, v = 240 - 35/0.99.
  EXPECT_NEAR(p.box_corners[0].pixel.x(), 345.2525252525, kHandTolerancePx);
  EXPECT_NEAR(p.box_corners[0].pixel.y(), 204.6464646465, kHandTolerancePx);
  // Corner 7 (+,+,+) = (0.15, -0.03, 1.01): u = 320 + 75/1.01, v = 240 - 15/1.01.
  EXPECT_NEAR(p.box_corners[7].pixel.x(), 394.2574257426, kHandTolerancePx);
  EXPECT_NEAR(p.box_corners[7].pixel.y(), 225.1485148515, kHandTolerancePx);
  // Corner 3 (+,+,-) = (0.15, -0.03, 0.99): u = 320 + 75/0.99, v = 240 - 15/0.99.
  EXPECT_NEAR(p.box_corners[3].pixel.x(), 395.7575757576, kHandTolerancePx);
  EXPECT_NEAR(p.box_corners[3].pixel.y(), 224.8484848485, kHandTolerancePx);
  // The centre (0.1, -0.05, 1): (370, 215). Head on the axis: the principal point.
  EXPECT_NEAR(p.object_center.pixel.x(), 370.0, kHandTolerancePx);
  EXPECT_NEAR(p.object_center.pixel.y(), 215.0, kHandTolerancePx);
  EXPECT_NEAR((p.head.pixel - Eigen::Vector2d(320, 240)).norm(), 0, kHandTolerancePx);
  EXPECT_NEAR((p.gaze_end.pixel - Eigen::Vector2d(320, 240)).norm(), 0, kHandTolerancePx);
  for (const ProjectedPoint& c : p.box_corners) EXPECT_TRUE(c.in_front && c.in_image);

  // Turned 90 deg about z, at (0, 0, 2): corner 1 (+0.2, -0.1, -0.05) -> Rz(90) -> (0.1, 0.2,
  // -0.05) -> world (0.1, 0.2, 1.95): u = 320 + 50/1.95, v = 240 + 100/1.95.
  s.box_half_extents = Eigen::Vector3d(0.2, 0.1, 0.05);
  s.world_from_object =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ())),
              Eigen::Vector3d(0, 0, 2));
  const ProjectedUser q = ProjectUser(s, true, camera, world_from_cam);
  EXPECT_NEAR(q.box_corners[1].pixel.x(), 345.6410256410, kHandTolerancePx);
  EXPECT_NEAR(q.box_corners[1].pixel.y(), 291.2820512821, kHandTolerancePx);

  // Behind the camera: not projected.
  s.world_from_object.translation = Eigen::Vector3d(0, 0, -1);
  const ProjectedUser r = ProjectUser(s, true, camera, world_from_cam);
  EXPECT_FALSE(r.object_center.in_front);
  EXPECT_FALSE(r.box_corners[0].in_front);
  EXPECT_TRUE(std::isnan(r.object_center.pixel.x()));
}

TEST(RemoteViewProjection, TwoUsersMatchOpenCvThroughADistortedSceneCamera) {
  const Scene scene = LoadScene(std::string(TP_SCENES_DIR) + "/docking_remote.yaml");
  const PinholeCamera& camera = scene.camera("cam2").camera;
  const Rigid3d world_from_cam = scene.WorldFrom("cam2", 0.0);
  const Rigid3d cam_from_world = world_from_cam.Inverse();
  cv::Mat K, dist, rvec, tvec;
  K = (cv::Mat_<double>(3, 3) << camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0, 1);
  const std::array<double, 5> d = camera.distortion().ToArray();
  dist = (cv::Mat_<double>(1, 5) << d[0], d[1], d[2], d[3], d[4]);
  const Eigen::Matrix3d Re = cam_from_world.RotationMatrix();
  cv::Mat R(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = Re(r, c);
  cv::Rodrigues(R, rvec);
  tvec = (cv::Mat_<double>(3, 1) << cam_from_world.translation.x(), cam_from_world.translation.y(),
          cam_from_world.translation.z());
  for (const UserStateSample& s : {UserA(), UserB()}) {
    const ProjectedUser p = ProjectUser(s, true, camera, world_from_cam);
    const std::array<Eigen::Vector3d, 8> corners = BoxCornersInObject(s.box_half_extents);
    std::vector<cv::Point3d> world;
    for (const Eigen::Vector3d& c : corners) {
      const Eigen::Vector3d w = s.world_from_object * c;
      world.emplace_back(w.x(), w.y(), w.z());
    }
    const Eigen::Vector3d h = s.world_from_head.translation;
    world.emplace_back(h.x(), h.y(), h.z());
    std::vector<cv::Point2d> peer;
    cv::projectPoints(world, rvec, tvec, K, dist, peer);
    for (int i = 0; i < 8; ++i) {
      ASSERT_TRUE(p.box_corners[i].in_image) << s.station_id << " corner " << i;
      EXPECT_NEAR(p.box_corners[i].pixel.x(), peer[i].x, kPeerTolerancePx) << s.station_id << i;
      EXPECT_NEAR(p.box_corners[i].pixel.y(), peer[i].y, kPeerTolerancePx) << s.station_id << i;
    }
    EXPECT_TRUE(p.head.in_image) << s.station_id;
    EXPECT_NEAR(p.head.pixel.x(), peer[8].x, kPeerTolerancePx);
    EXPECT_NEAR(p.head.pixel.y(), peer[8].y, kPeerTolerancePx);
  }
}

#ifdef TP_REMOTE_VIEW
std::string ReadText(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string UniquePartition() {
  static int counter = 0;
  return "tp_remote_view_test_" + std::to_string(getpid()) + "_" + std::to_string(++counter);
}

TEST(RemoteViewTool, DrawsBothPublishedStationsAtTheExpectedPixels) {
  const std::string dir = testing::MakeTempDir("remote_view");
  const std::string partition = UniquePartition();
  transport::DdsOptions dds;
  dds.partition = partition;
  transport::DdsParticipant participant(dds);
  transport::UserStatePublisherOptions oa, ob;
  oa.station_id = "station_a";
  ob.station_id = "station_b";
  transport::UserStatePublisher pa(participant, oa), pb(participant, ob);
  std::atomic<bool> stop{false};
  std::thread publisher([&] {
    while (!stop) {
      pa.Publish(UserA());
      pb.Publish(UserB());
      std::this_thread::sleep_for(std::chrono::milliseconds(10));  // 100 Hz
    }
  });
  const std::string png = dir + "/view.png";
  Subprocess tool({TP_REMOTE_VIEW, "--partition", partition, "--duration", "2", "--camera", "cam2",
                   "--out", png, "--threads", "1", "--min-stations", "2", "--quiet"});
  const ExitStatus st = tool.Wait();
  stop = true;
  publisher.join();
  ASSERT_TRUE(st.exited && st.code == 0) << st.ToString();

  const cv::Mat image = cv::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << png;
  EXPECT_EQ(image.cols, 640);
  EXPECT_EQ(image.rows, 480);
  const Json report = Json::parse(ReadText(dir + "/view.json"));
  ASSERT_EQ(report["stations"].size(), 2u);

  const Scene scene = LoadScene(std::string(TP_SCENES_DIR) + "/docking_remote.yaml");
  const PinholeCamera& camera = scene.camera("cam2").camera;
  const Rigid3d world_from_cam = scene.WorldFrom("cam2", 0.0);
  const UserStateSample users[2] = {UserA(), UserB()};
  for (int k = 0; k < 2; ++k) {
    const Json& j = report["stations"][k];
    EXPECT_EQ(j["station_id"], users[k].station_id);  // sorted by id
    EXPECT_TRUE(j["alive"].get<bool>());
    const ProjectedUser want = ProjectUser(users[k], true, camera, world_from_cam);
    ASSERT_EQ(j["box_corners_px"].size(), 8u);
    for (int i = 0; i < 8; ++i) {
      EXPECT_NEAR(j["box_corners_px"][i][0].get<double>(), want.box_corners[i].pixel.x(),
                  kToolTolerancePx);
      EXPECT_NEAR(j["box_corners_px"][i][1].get<double>(), want.box_corners[i].pixel.y(),
                  kToolTolerancePx);
    }
    EXPECT_NEAR(j["object_center_px"][0].get<double>(), want.object_center.pixel.x(),
                kToolTolerancePx);
    EXPECT_NEAR(j["object_center_px"][1].get<double>(), want.object_center.pixel.y(),
                kToolTolerancePx);
    EXPECT_NEAR(j["head_px"][0].get<double>(), want.head.pixel.x(), kToolTolerancePx);
    EXPECT_NEAR(j["head_px"][1].get<double>(), want.head.pixel.y(), kToolTolerancePx);
    // The outline is drawn there: most corner pixels carry the station's colour exactly (a label
    // or the other station may cover a few).
    const cv::Scalar c = StationColor(k);
    int coloured = 0;
    for (const ProjectedPoint& p : want.box_corners) {
      const cv::Vec3b px = image.at<cv::Vec3b>(static_cast<int>(std::lround(p.pixel.y())),
                                               static_cast<int>(std::lround(p.pixel.x())));
      if (px[0] == c[0] && px[1] == c[1] && px[2] == c[2]) ++coloured;
    }
    EXPECT_GE(coloured, 4) << users[k].station_id;
  }
  EXPECT_EQ(report["rejected"]["unknown_station"], 0);
  std::filesystem::remove_all(dir);
}

// A one-camera dataset (cam2 of docking_remote, its calibration and pose) with one flat grey
// frame: the recorded-image mode draws into it with that camera's model.
std::string WriteGreyDataset(const std::string& root) {
  const Scene scene = LoadScene(std::string(TP_SCENES_DIR) + "/docking_remote.yaml");
  Rig rig("one_camera");
  RigCamera rc;
  rc.name = "cam2";
  rc.camera = scene.camera("cam2").camera;
  rc.world_from_cam = scene.WorldFrom("cam2", 0.0);
  rig.AddCamera(rc);
  DatasetInfo info;
  info.name = "grey";
  info.fps = 10;
  info.cameras = {"cam2"};
  DatasetWriter writer(root, rig, info);
  FrameSet fs;
  fs.index = 0;
  Frame f;
  f.camera = CameraId{0};
  f.camera_name = "cam2";
  f.frame_index = 0;
  f.image = cv::Mat(rc.camera.height(), rc.camera.width(), CV_8UC3, cv::Scalar(128, 128, 128));
  fs.frames.push_back(f);
  writer.Write(fs);
  writer.Close();
  return root;
}

TEST(RemoteViewTool, DrawsIntoARecordedDatasetImage) {
  const std::string dir = testing::MakeTempDir("remote_view_ds");
  const std::string root = WriteGreyDataset(dir + "/grey");
  const std::string partition = UniquePartition();
  transport::DdsOptions dds;
  dds.partition = partition;
  transport::DdsParticipant participant(dds);
  transport::UserStatePublisherOptions oa;
  oa.station_id = "station_a";
  transport::UserStatePublisher pa(participant, oa);
  std::atomic<bool> stop{false};
  std::thread publisher([&] {
    while (!stop) {
      pa.Publish(UserA());
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  const std::string png = dir + "/view.png";
  Subprocess tool({TP_REMOTE_VIEW, "--partition", partition, "--duration", "1", "--dataset", root,
                   "--frame", "0", "--camera", "cam2", "--out", png, "--quiet"});
  const ExitStatus st = tool.Wait();
  stop = true;
  publisher.join();
  ASSERT_TRUE(st.exited && st.code == 0) << st.ToString();
  const Json report = Json::parse(ReadText(dir + "/view.json"));
  ASSERT_EQ(report["stations"].size(), 1u);
  EXPECT_EQ(report["dataset"], root);
  const Scene scene = LoadScene(std::string(TP_SCENES_DIR) + "/docking_remote.yaml");
  const ProjectedUser want =
      ProjectUser(UserA(), true, scene.camera("cam2").camera, scene.WorldFrom("cam2", 0.0));
  const Json& j = report["stations"][0];
  for (int i = 0; i < 8; ++i) {
    EXPECT_NEAR(j["box_corners_px"][i][0].get<double>(), want.box_corners[i].pixel.x(),
                kToolTolerancePx);
    EXPECT_NEAR(j["box_corners_px"][i][1].get<double>(), want.box_corners[i].pixel.y(),
                kToolTolerancePx);
  }
  // Drawn into the recorded image: grey where nothing is drawn, the station's colour on the box.
  const cv::Mat image = cv::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.at<cv::Vec3b>(470, 5), cv::Vec3b(128, 128, 128));
  const cv::Scalar c = StationColor(0);
  const Eigen::Vector2d p = want.box_corners[0].pixel;
  EXPECT_EQ(image.at<cv::Vec3b>(static_cast<int>(std::lround(p.y())),
                                static_cast<int>(std::lround(p.x()))),
            cv::Vec3b(c[0], c[1], c[2]));
  std::filesystem::remove_all(dir);
}

// Runs the tool with `extra` flags; returns its exit code and stderr.
int RunTool(const std::vector<std::string>& extra, std::string* err) {
  const std::string dir = testing::MakeTempDir("remote_view_err");
  std::vector<std::string> argv = {TP_REMOTE_VIEW, "--partition", UniquePartition(),
                                   "--quiet",      "--out",       dir + "/v.png"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  SubprocessOptions so;
  so.stderr_path = dir + "/err.txt";
  so.stdout_path = dir + "/out.txt";
  Subprocess tool(argv, so);
  const ExitStatus st = tool.Wait();
  *err = ReadText(dir + "/err.txt");
  std::filesystem::remove_all(dir);
  return st.exited ? st.code : -1;
}

TEST(RemoteViewTool, BadInputAndNoStationsGiveMeaningfulExitCodes) {
  std::string err;
  EXPECT_EQ(RunTool({"--camera", "nosuch", "--duration", "0"}, &err), 3);
  EXPECT_NE(err.find("--camera 'nosuch'"), std::string::npos) << err;
  EXPECT_NE(err.find("cam0"), std::string::npos) << err;
  EXPECT_EQ(RunTool({"--scene", "/nonexistent/scene.yaml", "--duration", "0"}, &err), 3);
  EXPECT_NE(err.find("/nonexistent/scene.yaml"), std::string::npos) << err;
  EXPECT_EQ(RunTool({"--duration", "-1"}, &err), 3);
  EXPECT_NE(err.find("--duration"), std::string::npos) << err;
  EXPECT_EQ(RunTool({"--no-such-flag"}, &err), 2);
  EXPECT_EQ(RunTool({"--scene", "a.yaml", "--dataset", "b", "--duration", "0"}, &err), 3);
  EXPECT_NE(err.find("give one of them"), std::string::npos) << err;
  const std::string dir = testing::MakeTempDir("remote_view_ds_err");
  const std::string root = WriteGreyDataset(dir + "/grey");
  EXPECT_EQ(RunTool({"--dataset", root, "--frame", "1", "--duration", "0"}, &err), 3);
  EXPECT_NE(err.find("--frame 1"), std::string::npos) << err;
  EXPECT_EQ(RunTool({"--dataset", root, "--camera", "cam0", "--duration", "0"}, &err), 3);
  EXPECT_NE(err.find("unknown camera 'cam0'"), std::string::npos) << err;
  EXPECT_EQ(RunTool({"--dataset", dir + "/absent", "--duration", "0"}, &err), 3);
  EXPECT_NE(err.find(dir + "/absent"), std::string::npos) << err;
  std::filesystem::remove_all(dir);
  // Nobody publishes in this partition: the view is written, exit 1 says no station came.
  EXPECT_EQ(RunTool({"--duration", "0.3", "--threads", "1"}, &err), 1);
  EXPECT_NE(err.find("fewer than --min-stations 1"), std::string::npos) << err;
}
#endif

}  // namespace
}  // namespace tp::remote_view
