tp_library(NAME tp_local_station
  SRCS pose.cc npoint_pose.cc four_point_pose.cc fiducials.cc
  DEPS tp_datasets Ceres::ceres opencv_core opencv_imgproc opencv_calib3d)

tp_test(NAME local_station_tests
  SRCS pose_test.cc npoint_pose_test.cc four_point_pose_test.cc fiducials_test.cc
  DEPS tp_local_station)
