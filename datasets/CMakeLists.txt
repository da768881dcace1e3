tp_library(NAME tp_datasets SRCS dataset_io.cc middlebury.cc
  DEPS tp_calib opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
tp_test(NAME datasets_tests SRCS dataset_io_test.cc middlebury_test.cc DEPS tp_datasets)
