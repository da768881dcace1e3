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
