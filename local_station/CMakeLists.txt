tp_library(NAME tp_local_station
  SRCS pose.cc npoint_pose.cc four_point_pose.cc pose_refine.cc fiducials.cc registration.cc overlay.cc
  DEPS tp_datasets Ceres::ceres opencv_core opencv_imgproc opencv_calib3d opencv_photo)

tp_test(NAME local_station_tests
  SRCS pose_test.cc npoint_pose_test.cc four_point_pose_test.cc pose_refine_test.cc fiducials_test.cc registration_test.cc overlay_test.cc
  DEPS tp_local_station)

tp_binary(NAME tp_eval_pose SRCS tp_eval_pose.cc DEPS tp_local_station opencv_aruco opencv_imgcodecs)
tp_benchmark(NAME fiducials_benchmark SRCS fiducials_benchmark.cc DEPS tp_local_station)
target_compile_definitions(tp_eval_pose PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
tp_benchmark(NAME npoint_pose_benchmark SRCS npoint_pose_benchmark.cc DEPS tp_local_station opencv_calib3d)

# The station (issue 8): scene model, collision-model builder, haptic/vision/overlay loops over DDS.
# docking_scenario.cc (haptic_ctrl) is compiled in, as in haptic_ctrl's own binaries: it reads the
# synthetic scene through tp_datasets, which tp_haptic_ctrl does not depend on.
tp_library(NAME tp_station
  SRCS scene_model.cc voxel_mesh.cc station.cc ${CMAKE_SOURCE_DIR}/haptic_ctrl/docking_scenario.cc
  DEPS tp_local_station tp_haptic_ctrl tp_transport opencv_videoio opencv_imgcodecs)
tp_binary(NAME local_station SRCS local_station.cc DEPS tp_station)
tp_test(NAME station_tests SRCS scene_model_test.cc voxel_mesh_test.cc DEPS tp_station)
# Dataset player into the acquisition cluster (issue 8, part 4).
tp_binary(NAME tp_replay SRCS tp_replay.cc DEPS tp_acquisition tp_transport)
