# Fuzzing (issue 17 part 1). The fuzz targets (fuzz_targets.cc) are a library of both builds:
#  - the normal build (GCC) links them into fuzz_regression_tests, which replays the seed corpora
#    and every committed crash input (fuzz/corpus/, fuzz/regressions/) in `make test`;
#  - the fuzz build (-DTP_FUZZ=ON, clang; `make fuzz`) links each into a libFuzzer harness
#    fuzz_<name> (-fsanitize=fuzzer,address,undefined) and builds tp_fuzz_make_seeds.
# scene_model.cc is compiled in so that the targets need the transport but not the station's
# DDS threads, haptics and simulation (tp_station).
if(NOT TP_FUZZ)
  tp_library(NAME tp_fuzz_targets
    SRCS fuzz_targets.cc ${CMAKE_SOURCE_DIR}/local_station/scene_model.cc
    DEPS tp_transport tp_datasets tp_local_station tp_point_region)
else()
  # The fuzz build compiles only the sources the parsers need (about 30 instead of the ~100 of
  # the libraries above: the machines that fuzz are small), every one instrumented.
  set(_s ${CMAKE_SOURCE_DIR})
  find_package(CycloneDDS 0.10 REQUIRED)  # imported targets are per folder: found again here
  find_package(PkgConfig REQUIRED)
  find_package(nlohmann_json REQUIRED)
  pkg_check_modules(TP_ZSTD REQUIRED IMPORTED_TARGET libzstd)
  pkg_check_modules(TP_LZ4 REQUIRED IMPORTED_TARGET liblz4)
  tp_library(NAME tp_fuzz_targets
    SRCS fuzz_targets.cc
      ${_s}/core/check.cc ${_s}/core/yaml.cc
      ${_s}/calib/rig.cc ${_s}/calib/camera.cc ${_s}/calib/rigid_transform.cc
      ${_s}/datasets/dataset_io.cc ${_s}/datasets/synthetic/scene.cc
      ${_s}/datasets/synthetic/motion.cc ${_s}/datasets/synthetic/texture.cc
      ${_s}/acquisition/point_region.cc
      ${_s}/transport/region_codec.cc ${_s}/transport/synthetic_regions.cc
      ${_s}/transport/synthetic_rig.cc ${_s}/transport/region_subscriber.cc
      ${_s}/transport/dds_participant.cc ${_s}/transport/qos_profiles.cc
      ${_s}/local_station/site.cc ${_s}/local_station/registration.cc
      ${_s}/local_station/npoint_pose.cc ${_s}/local_station/scene_model.cc
      # registration.cc (the site's fiducial layout check) refers to the pose solvers and tracker.
      ${_s}/local_station/pose.cc ${_s}/local_station/four_point_pose.cc
      ${_s}/local_station/pose_refine.cc ${_s}/local_station/fiducials.cc
    DEPS Ceres::ceres CycloneDDS::ddsc PkgConfig::TP_ZSTD PkgConfig::TP_LZ4 Eigen3::Eigen
      Threads::Threads opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d
      nlohmann_json::nlohmann_json)
  # PRIVATE: the generated IDL sources are compiled once, here, not into every harness.
  target_link_libraries(tp_fuzz_targets PRIVATE tp_transport_idl)
  target_compile_definitions(tp_fuzz_targets PUBLIC
    TP_SITE_DIR="${CMAKE_SOURCE_DIR}/local_station/config"
    TP_SCENES_DIR="${CMAKE_SOURCE_DIR}/datasets/synthetic/scenes")
endif()

set(TP_FUZZ_NAMES region_decode station_sample rig_yaml camera_info dataset_yaml timestamps
  pose_stream pfm ply scene site)

if(TP_FUZZ)
  set(_fuzz_bins "")
  foreach(name ${TP_FUZZ_NAMES})
    add_executable(fuzz_${name} fuzz_${name}.cc)
    target_link_libraries(fuzz_${name} PRIVATE tp_fuzz_targets)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
    list(APPEND _fuzz_bins fuzz_${name})
  endforeach()
  add_executable(tp_fuzz_make_seeds make_seeds.cc)
  target_link_libraries(tp_fuzz_make_seeds PRIVATE tp_fuzz_targets)
  set_target_properties(tp_fuzz_make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  add_custom_target(fuzz_all DEPENDS ${_fuzz_bins} tp_fuzz_make_seeds)
else()
  tp_test(NAME fuzz_regression_tests SRCS fuzz_regression_test.cc DEPS tp_fuzz_targets)
  if(TARGET fuzz_regression_tests)
    target_compile_definitions(fuzz_regression_tests PRIVATE
      TP_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  endif()
endif()
