# The simulation layer: the simulated WAM device, the simulated user's hand and force sensor, and the
# docking scenario (issue 12 part 2). It sits above the controller (tp_haptic_ctrl) and the
# synthetic world (tp_datasets), apart from both; the controller never includes it.
tp_library(NAME tp_sim SRCS simulated_wam_device.cc docking_scenario.cc DEPS tp_haptic_ctrl tp_datasets)
# The residual free-space force a Compensation leaves (issue 14 part 4): free_space_residual.h.
target_sources(tp_sim PRIVATE free_space_residual.cc)
tp_test(NAME free_space_residual_test SRCS free_space_residual_test.cc DEPS tp_sim tp_haptic_ctrl)
tp_test(NAME docking_scenario_test SRCS docking_scenario_test.cc DEPS tp_sim tp_haptic_ctrl)
