// tp_calibrate hand-eye: fiducials_from_tool from arm poses and camera poses of the target.
#include <cstdio>
#include <map>
#include <opencv2/calib3d.hpp>
#include <sstream>

#include "apps/tp_calibrate/commands.h"
#include "calib/hand_eye.h"
#include "core/check.h"
#include "core/cli.h"
#include "core/json.h"
#include "core/yaml.h"
#include "datasets/dataset_io.h"

namespace tp {
namespace {

std::string MatrixYaml(const Rigid3d& T) {
  std::ostringstream s;
  s.precision(17);
  const Eigen::Matrix<double, 3, 4> M = T.ToMatrix3x4();
  s << "[";
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) s << (r || c ? ", " : "") << M(r, c);
  s << "]";
  return s.str();
}

}  // namespace

int RunHandEyeCommand(int argc, char** argv) {
  ArgParser args(
      "tp_calibrate hand-eye",
      "Arm poses (robot_from_tool) and head-camera poses of the target (cam_from_fiducials), taken "
      "with\n"
      "the camera held still while the arm moves the target, -> fiducials_from_tool (and "
      "cam_from_robot).\n"
      "Pose files are pose streams in the dataset format (datasets/README.md); poses pair by frame "
      "index.\n"
      "OpenCV's calibrateHandEye (Tsai, Park, Daniilidis) runs on the same data as a peer.");
  std::string robot_file, cam_file, out = "hand_eye.yaml";
  bool json = false;
  args.AddString("--robot-from-tool", &robot_file, "FILE", "pose stream of the arm's end effector");
  args.AddString("--cam-from-fiducials", &cam_file, "FILE",
                 "pose stream of the target seen by the camera");
  args.AddString("--out", &out, "FILE",
                 "result YAML (fiducials_from_tool, tool_from_fiducials, cam_from_robot)");
  args.AddFlag("--json", &json, "print the result as JSON on stdout");
  if (const int code = args.Parse(argc, argv); code >= 0) return code;
  if (robot_file.empty() || cam_file.empty()) {
    std::fprintf(
        stderr,
        "tp_calibrate hand-eye: needs --robot-from-tool and --cam-from-fiducials (see --help)\n");
    return kExitUsage;
  }
  return RunWithExitCodes("tp_calibrate hand-eye", [&]() -> int {
    const PoseStream robot = ReadPoseStream(robot_file), cam = ReadPoseStream(cam_file);
    std::map<int64_t, Rigid3d> by_frame;
    for (const TimedPose& p : robot.poses) by_frame[p.frame_index] = p.pose;
    std::vector<Rigid3d> B, C;
    for (const TimedPose& p : cam.poses) {
      const auto it = by_frame.find(p.frame_index);
      if (it == by_frame.end()) continue;
      B.push_back(it->second);
      C.push_back(p.pose);
    }
    TP_THROW_UNLESS(B.size() >= 3, cam_file << " and " << robot_file << ": only " << B.size()
                                            << " frames appear in both pose streams, need 3");
    const HandEyeResult r = CalibrateHandEye(B, C);
    const Rigid3d fiducials_from_tool = r.tool_from_fiducials.Inverse();
    std::ostringstream y;
    y << "# tp_calibrate hand-eye from " << B.size() << " pose pairs; residual RMS "
      << r.rms_rotation_rad * 180 / M_PI << " deg, " << r.rms_translation_m * 1000 << " mm\n";
    y << "fiducials_from_tool: " << MatrixYaml(fiducials_from_tool) << "\n";
    y << "tool_from_fiducials: " << MatrixYaml(r.tool_from_fiducials) << "\n";
    y << "cam_from_robot: " << MatrixYaml(r.cam_from_robot) << "\n";
    WriteTextFile(out, y.str());
    std::fprintf(stderr, "%zu pose pairs, residual RMS %.4f deg / %.3f mm -> %s\n", B.size(),
                 r.rms_rotation_rad * 180 / M_PI, r.rms_translation_m * 1000, out.c_str());
    if (json) {
      Json js;
      js["pairs"] = B.size();
      js["rms_rotation_deg"] = r.rms_rotation_rad * 180 / M_PI;
      js["rms_translation_mm"] = r.rms_translation_m * 1000;
      const Eigen::Vector3d& t = r.tool_from_fiducials.translation;
      js["tool_from_fiducials_t"] = {t.x(), t.y(), t.z()};
      const std::pair<const char*, cv::HandEyeCalibrationMethod> peers[] = {
          {"opencv_tsai", cv::CALIB_HAND_EYE_TSAI},
          {"opencv_park", cv::CALIB_HAND_EYE_PARK},
          {"opencv_daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS}};
      Json& peers_json = js["peers"];
      for (const auto& [name, method] : peers) {
        const Rigid3d p = HandEyeOpenCv(B, C, method);
        peers_json[name] = {
            {"translation_diff_mm", 1000 * (p.translation - t).norm()},
            {"rotation_diff_deg",
             RotationAngleBetween(p.rotation, r.tool_from_fiducials.rotation) * 180 / M_PI}};
      }
      std::printf("%s\n", DumpJson(js).c_str());
    }
    return kExitOk;
  });
}

}  // namespace tp
