# The point-region contract (no heavy dependencies: the transport links it too).
tp_library(NAME tp_point_region SRCS point_region.cc DEPS tp_core Eigen3::Eigen)
