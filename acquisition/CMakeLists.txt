# The point-region contract (no heavy dependencies: the transport links it too).
tp_library(NAME tp_point_region SRCS point_region.cc DEPS tp_core Eigen3::Eigen)

# Background model, change masks, regions and their tracking (issue 3 part 4).
tp_library(NAME tp_change SRCS change_detector.cc DEPS tp_core opencv_core opencv_imgproc)
tp_test(NAME change_detector_tests SRCS change_detector_test.cc DEPS tp_change tp_datasets)

# Rectification and the trinocular matcher.
tp_library(NAME tp_stereo SRCS rectify.cc stereo_options.cc stereo_matcher.cc DEPS tp_calib opencv_core opencv_imgproc)
# OpenCV's matchers as peers, with the settings and the scoring every comparison shares.
tp_library(NAME tp_stereo_peers SRCS stereo_peers.cc DEPS tp_stereo opencv_calib3d)
# -O3 and IEEE relaxations that let the compare-and-select loops vectorise (the kernels see only
# finite values: 8-bit images, scores with a clamped denominator).
set_source_files_properties(stereo_matcher.cc PROPERTIES COMPILE_OPTIONS
  "-O3;-fno-trapping-math;-fno-math-errno;-ffinite-math-only;-fno-signed-zeros;-ffp-contract=off")
tp_test(NAME stereo_tests SRCS stereo_test.cc DEPS tp_stereo tp_stereo_peers tp_datasets)

# Fusion of all triples' points (issue 3 part 5): PCL stays inside fusion.cc. Only the components
# used are linked (pcl_io would drag VTK and Qt in; DEPENDENCIES.md).
find_package(PCL 1.13 REQUIRED COMPONENTS common filters kdtree search)
tp_library(NAME tp_fusion SRCS fusion.cc DEPS tp_point_region pcl_common pcl_filters pcl_kdtree pcl_search)
target_include_directories(tp_fusion SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(tp_fusion PRIVATE ${PCL_DEFINITIONS})
tp_test(NAME fusion_tests SRCS fusion_test.cc DEPS tp_fusion)

# One triple's chain: rectify, change, depth in changed regions, textured point regions.
tp_library(NAME tp_acquisition SRCS triple_pipeline.cc acquisition_node.cc DEPS tp_stereo tp_change tp_point_region tp_datasets)
tp_test(NAME acquisition_tests SRCS triple_pipeline_test.cc DEPS tp_acquisition)
tp_benchmark(NAME stereo_benchmark SRCS stereo_benchmark.cc DEPS tp_stereo opencv_calib3d)
tp_benchmark(NAME change_benchmark SRCS change_benchmark.cc DEPS tp_change)
tp_test(NAME stereo_alloc_tests SRCS stereo_alloc_test.cc DEPS tp_stereo)
