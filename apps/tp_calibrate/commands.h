// The subcommands of tp_calibrate; each takes (argc, argv) with argv[0] = its name, returns an exit code.
#pragma once

namespace tp {

int RunIntrinsicsCommand(int argc, char** argv);  // calib/tools/intrinsics_command.cc
int RunStereoCommand(int argc, char** argv);      // calib/tools/intrinsics_command.cc
int RunRigCommand(int argc, char** argv);         // calib/tools/rig_command.cc
int RunHandEyeCommand(int argc, char** argv);     // calib/tools/hand_eye_command.cc
int RunReportCommand(int argc, char** argv);      // calib/tools/report_command.cc
int RunEvalTempleCommand(int argc, char** argv);  // calib/tools/eval_temple_command.cc

}  // namespace tp
