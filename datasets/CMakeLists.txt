tp_library(NAME tp_datasets
  SRCS dataset_io.cc middlebury.cc frame_source.cc
       synthetic/texture.cc synthetic/motion.cc synthetic/scene.cc synthetic/renderer.cc
  DEPS tp_calib opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio embree)
target_compile_definitions(tp_datasets PUBLIC TP_SCENES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/synthetic/scenes")

tp_test(NAME datasets_tests SRCS dataset_io_test.cc middlebury_test.cc DEPS tp_datasets)
tp_test(NAME synthetic_tests SRCS synthetic/scene_test.cc synthetic/renderer_test.cc frame_source_test.cc
  DEPS tp_datasets)
tp_benchmark(NAME render_benchmark SRCS synthetic/render_benchmark.cc DEPS tp_datasets)
# Mesh files (PLY, OBJ) for the scenes' `shape: mesh` (issue 16 part 2).
target_sources(tp_datasets PRIVATE synthetic/mesh_file.cc)
tp_test(NAME mesh_file_tests SRCS synthetic/mesh_file_test.cc DEPS tp_datasets)
