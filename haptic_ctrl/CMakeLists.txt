find_package(fcl 0.7 REQUIRED)
tp_library(NAME tp_haptic_ctrl
  SRCS wam_model.cc friction.cc sim_wam.cc identification.cc ripple.cc contact.cc haptic_controller.cc
       haptic_device.cc rt_loop.cc
  DEPS tp_calib Eigen3::Eigen fcl)
target_compile_definitions(tp_haptic_ctrl PUBLIC TP_HAPTIC_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")
tp_test(NAME haptic_ctrl_tests SRCS wam_model_test.cc friction_test.cc sim_wam_test.cc identification_test.cc ripple_test.cc
  contact_test.cc haptic_controller_test.cc docking_scenario.cc DEPS tp_haptic_ctrl tp_datasets)
# Own binary: it replaces the global operator new to count allocations.
tp_test(NAME haptic_alloc_test SRCS haptic_alloc_test.cc docking_scenario.cc DEPS tp_haptic_ctrl tp_datasets)
tp_benchmark(NAME wam_model_benchmark SRCS wam_model_benchmark.cc DEPS tp_haptic_ctrl)
if(TARGET wam_model_benchmark)
  target_compile_definitions(wam_model_benchmark PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
tp_binary(NAME tp_eval_haptics SRCS tp_eval_haptics.cc docking_scenario.cc DEPS tp_haptic_ctrl tp_datasets)
target_compile_definitions(tp_eval_haptics PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
