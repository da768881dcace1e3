// tp_calibrate: camera calibration. Subcommands:
//   intrinsics  chessboard images -> intrinsics and distortion (OpenCV), project camera file +
//   camera_info stereo      synchronized chessboard pairs -> stereo extrinsics rig         images
//   of all rig cameras -> the rig (COLMAP, then a Ceres bundle adjustment) hand-eye    arm poses +
//   camera poses of the target -> fiducials_from_tool (Ceres; OpenCV as a peer) report      a rig +
//   a dataset -> calibration report (epipolar / rectified residuals, depth reprojection)
// `tp_calibrate SUBCOMMAND --help` describes each.
#include <cstdio>
#include <cstring>
#include <string>

#include "apps/tp_calibrate/commands.h"
#include "core/cli.h"

int main(int argc, char** argv) {
  const char* usage =
      "usage: tp_calibrate SUBCOMMAND [options]\n\n"
      "subcommands:\n"
      "  intrinsics  chessboard images -> intrinsics, distortion, per-image errors (OpenCV)\n"
      "  stereo      synchronized chessboard pairs -> extrinsics between two cameras\n"
      "  rig         images of every rig camera -> calibrated rig (COLMAP + Ceres)\n"
      "  hand-eye    arm and camera poses -> fiducials_from_tool (Ceres; OpenCV as a peer)\n"
      "  report      rig + dataset -> calibration report: rectified and epipolar residuals, "
      "reprojection\n"
      "  eval-temple COLMAP on the real templeSparseRing views vs their published poses (an "
      "evaluation)\n\n"
      "`tp_calibrate SUBCOMMAND --help` for its options.\n"
      "exit codes: 0 ok, 1 failure, 2 usage error, 3 bad input data\n";
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::fputs(usage, argc < 2 ? stderr : stdout);
    return argc < 2 ? tp::kExitUsage : tp::kExitOk;
  }
  const std::string cmd = argv[1];
  // Each subcommand parses argv[1..] (its own name as the program name).
  if (cmd == "intrinsics") return tp::RunIntrinsicsCommand(argc - 1, argv + 1);
  if (cmd == "stereo") return tp::RunStereoCommand(argc - 1, argv + 1);
  if (cmd == "rig") return tp::RunRigCommand(argc - 1, argv + 1);
  if (cmd == "hand-eye") return tp::RunHandEyeCommand(argc - 1, argv + 1);
  if (cmd == "report") return tp::RunReportCommand(argc - 1, argv + 1);
  if (cmd == "eval-temple") return tp::RunEvalTempleCommand(argc - 1, argv + 1);
  std::fprintf(stderr, "tp_calibrate: unknown subcommand '%s'\n\n%s", cmd.c_str(), usage);
  return tp::kExitUsage;
}
