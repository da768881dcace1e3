// The subcommands of tp_calibrate; each takes (argc, argv) with argv[0] = its name, returns an exit
// code.
#pragma once

namespace tp {

int RunIntrinsicsCommand(int argc, char** argv);  // apps/tp_calibrate/intrinsics_command.cc
int RunStereoCommand(int argc, char** argv);      // apps/tp_calibrate/intrinsics_command.cc
int RunRigCommand(int argc, char** argv);         // apps/tp_calibrate/rig_command.cc
int RunHandEyeCommand(int argc, char** argv);     // apps/tp_calibrate/hand_eye_command.cc
int RunReportCommand(int argc, char** argv);      // apps/tp_calibrate/report_command.cc
int RunEvalTempleCommand(int argc, char** argv);  // apps/tp_calibrate/eval_temple_command.cc

}  // namespace tp
