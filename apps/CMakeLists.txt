# Every binary of the project, one folder each (COLMAP's exe/ pattern). This is the only layer that
# wires modules of different layers together; libraries never include anything from here. The
# target names are the commands users run; all land in build/bin/.

tp_binary(NAME tp_synth SRCS tp_synth/tp_synth.cc DEPS tp_datasets)

tp_binary(NAME tp_calibrate
  SRCS tp_calibrate/tp_calibrate.cc tp_calibrate/intrinsics_command.cc tp_calibrate/rig_command.cc
       tp_calibrate/hand_eye_command.cc tp_calibrate/report_command.cc tp_calibrate/eval_temple_command.cc
  DEPS tp_calib tp_datasets)

tp_binary(NAME tp_eval_stereo SRCS tp_eval_stereo/tp_eval_stereo.cc DEPS tp_stereo tp_stereo_peers tp_datasets)
tp_binary(NAME tp_acquire SRCS tp_acquire/tp_acquire.cc DEPS tp_acquisition tp_fusion tp_transport)

tp_binary(NAME tp_publish_synthetic SRCS tp_publish_synthetic/tp_publish_synthetic.cc DEPS tp_transport)
tp_binary(NAME tp_listen SRCS tp_listen/tp_listen.cc DEPS tp_transport)
# Benchmark program (not a test): codec vs raw vs Draco, DDS vs ddsperf; JSON with --json.
if(TP_BUILD_BENCHMARKS)
  find_package(draco REQUIRED)
  tp_binary(NAME tp_bench_transport SRCS tp_bench_transport/tp_bench_transport.cc DEPS tp_transport draco::draco)
  add_dependencies(tp_bench_transport tp_publish_synthetic)
endif()

tp_binary(NAME tp_eval_haptics SRCS tp_eval_haptics/tp_eval_haptics.cc DEPS tp_haptic_ctrl tp_sim)
target_compile_definitions(tp_eval_haptics PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

tp_binary(NAME tp_eval_pose SRCS tp_eval_pose/tp_eval_pose.cc DEPS tp_local_station opencv_aruco opencv_imgcodecs)
target_compile_definitions(tp_eval_pose PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

tp_binary(NAME local_station SRCS local_station/local_station.cc DEPS tp_station)
# Dataset player into the acquisition cluster; --mcap plays a tp_record recording (issue 18).
tp_binary(NAME tp_replay SRCS tp_replay/tp_replay.cc DEPS tp_acquisition tp_transport tp_mcap)
# Skin and bone surfaces from a CT volume (issue 16 part 1); the CT registered to the acquired
# patient, ours against Open3D (part 3; the peer's venv: scripts/py_open3d.sh BUILD).
tp_binary(NAME tp_anatomy SRCS tp_anatomy/tp_anatomy.cc DEPS tp_ct_anatomy)
tp_binary(NAME tp_bench_registration SRCS tp_bench_registration/tp_bench_registration.cc
  DEPS tp_ct_registration tp_patient_view tp_ct_anatomy)
target_compile_definitions(tp_bench_registration PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  TP_BINARY_DIR="${CMAKE_BINARY_DIR}")
# MCAP recorder (issue 18): records, repairs and lists MCAP files (transport/mcap/).
tp_binary(NAME tp_record SRCS tp_record/tp_record.cc DEPS tp_mcap)
if(TP_BUILD_BENCHMARKS)  # benchmark program: tp_record against tp_listen on one stream, JSON
  tp_binary(NAME tp_bench_record SRCS tp_record/tp_bench_record.cc DEPS tp_core)
  add_dependencies(tp_bench_record tp_record tp_listen tp_publish_synthetic)
endif()
# Collaboration (issue 19): a synthetic user on tp_user_state, the remote site's view of the local
# users, and the user-state latency benchmark (against ddsperf).
add_subdirectory(tp_user_sim)
add_subdirectory(tp_remote_view)
add_subdirectory(tp_bench_user_state)
# Live view over the Foxglove WebSocket protocol (issue 18 part 5): tp_foxglove, tp_bench_foxglove.
add_subdirectory(tp_foxglove)
