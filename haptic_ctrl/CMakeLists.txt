find_package(fcl 0.7 REQUIRED)
tp_library(NAME tp_haptic_ctrl
  SRCS wam_model.cc friction.cc sim_wam.cc identification.cc identification_pipeline.cc ripple.cc
       collision_model.cc
       contact_config.cc contact.cc haptic_controller.cc
       haptic_device.cc rt_loop.cc
  DEPS tp_calib Eigen3::Eigen fcl)
target_compile_definitions(tp_haptic_ctrl PUBLIC TP_HAPTIC_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")
# The controller's tests drive it with the simulated arm and the docking scenario of sim/ (tp_sim,
# declared after this folder): a test may use the simulation layer as its fixture; the library
# never does.
tp_test(NAME haptic_ctrl_tests SRCS wam_model_test.cc friction_test.cc sim_wam_test.cc identification_test.cc ripple_test.cc
  collision_model_test.cc contact_config_test.cc contact_test.cc haptic_controller_test.cc
  DEPS tp_haptic_ctrl tp_sim)
# Own binary: it replaces the global operator new to count allocations.
tp_test(NAME haptic_alloc_test SRCS haptic_alloc_test.cc DEPS tp_haptic_ctrl tp_sim)
tp_benchmark(NAME wam_model_benchmark SRCS wam_model_benchmark.cc DEPS tp_haptic_ctrl)
if(TARGET wam_model_benchmark)
  target_compile_definitions(wam_model_benchmark PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
# Identified compensation files (issue 14 part 4): compensation_io.h, config/wam_identified.yaml.
target_sources(tp_haptic_ctrl PRIVATE compensation_io.cc)
tp_test(NAME compensation_io_test SRCS compensation_io_test.cc DEPS tp_haptic_ctrl tp_sim)
# Delayed coupling between two users' held objects (issue 19 part 2): wave variables; its own
# binary because it counts allocations (core/malloc_counter.h).
target_sources(tp_haptic_ctrl PRIVATE delayed_coupling.cc)
tp_test(NAME haptic_delayed_coupling_test SRCS delayed_coupling_test.cc DEPS tp_haptic_ctrl)
# Layered tissue contact of the surgery probe (issue 16 part 4): signed distance grids, the
# passivity observer / controller, the probe's controller and the press harness; the allocation
# test is its own binary (core/malloc_counter.h).
target_sources(tp_haptic_ctrl PRIVATE tissue_sdf.cc tissue_contact.cc tissue_controller.cc
  tissue_press.cc)
tp_test(NAME haptic_tissue_tests SRCS tissue_contact_test.cc DEPS tp_haptic_ctrl tp_sim)
tp_test(NAME haptic_tissue_alloc_test SRCS tissue_alloc_test.cc DEPS tp_haptic_ctrl tp_sim)
# Other users' held objects as moving obstacles of the haptic loop (issue 19 part 2, touch):
# box-box contact, the lock-free obstacle hand-off, the two-user delay test; the allocation test
# and the Step benchmark are their own binaries.
target_sources(tp_haptic_ctrl PRIVATE moving_obstacles.cc)
tp_test(NAME haptic_obstacle_tests SRCS moving_obstacles_test.cc DEPS tp_haptic_ctrl tp_sim)
tp_test(NAME haptic_obstacle_alloc_test SRCS moving_obstacles_alloc_test.cc
  DEPS tp_haptic_ctrl tp_sim)
tp_benchmark(NAME haptic_obstacle_benchmark SRCS moving_obstacles_benchmark.cc
  DEPS tp_haptic_ctrl tp_sim)
