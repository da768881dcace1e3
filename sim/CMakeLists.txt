# The simulation layer: the simulated WAM device, the simulated user's hand and force sensor, and the
# docking scenario (issue 12 part 2). It sits above the controller (tp_haptic_ctrl) and the
# synthetic world (tp_datasets), apart from both; the controller never includes it.
tp_library(NAME tp_sim SRCS simulated_wam_device.cc docking_scenario.cc DEPS tp_haptic_ctrl tp_datasets)
