tp_library(NAME tp_local_station
  SRCS pose.cc npoint_pose.cc four_point_pose.cc pose_refine.cc fiducials.cc registration.cc overlay.cc
  DEPS tp_datasets Ceres::ceres opencv_core opencv_imgproc opencv_calib3d opencv_photo)

tp_test(NAME local_station_tests
  SRCS pose_test.cc npoint_pose_test.cc four_point_pose_test.cc pose_refine_test.cc fiducials_test.cc registration_test.cc overlay_test.cc
  DEPS tp_local_station)

tp_benchmark(NAME fiducials_benchmark SRCS fiducials_benchmark.cc DEPS tp_local_station)
tp_benchmark(NAME npoint_pose_benchmark SRCS npoint_pose_benchmark.cc DEPS tp_local_station opencv_calib3d)

# The station (issue 8): scene model, collision-model builder, haptic/vision/overlay loops over DDS,
# with the simulated arm and user of sim/ (tp_sim).
tp_library(NAME tp_station
  SRCS scene_model.cc voxel_mesh.cc station.cc
  DEPS tp_local_station tp_haptic_ctrl tp_sim tp_transport opencv_videoio opencv_imgcodecs)
tp_test(NAME station_tests SRCS scene_model_test.cc voxel_mesh_test.cc DEPS tp_station)
