tp_library(NAME tp_calib SRCS rigid_transform.cc camera.cc rig.cc
  DEPS tp_core Eigen3::Eigen opencv_core)
tp_test(NAME calib_tests SRCS rigid_transform_test.cc camera_test.cc rig_test.cc
  DEPS tp_calib opencv_calib3d opencv_imgproc)
tp_benchmark(NAME camera_benchmark SRCS camera_benchmark.cc DEPS tp_calib opencv_calib3d)
