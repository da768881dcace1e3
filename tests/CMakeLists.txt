# Cross-module scenarios and end-to-end checks.
if(TP_BUILD_TESTS)
  add_test(NAME tp_synth_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tp_synth_cli_test.sh $<TARGET_FILE:tp_synth>)
endif()
tp_test(NAME rig_calibration_test SRCS rig_calibration_test.cc DEPS tp_calib tp_datasets)
# COLMAP on 21 rendered images: label it slow and give it time (applied after gtest discovery); 60-90 s
# on a quiet 2-core machine, 790 s measured when five builds shared it (load 8), hence 1200 s. COST
# makes ctest start it first: on a clean clone there is no cost data, and started last it alone
# would make the suite's last three minutes.
if(TP_BUILD_TESTS)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/rig_calibration_test_properties.cmake
    "set_tests_properties(RigCalibration.SyntheticSevenCameraRigFromThreeShots PROPERTIES LABELS slow TIMEOUT 1200 COST 10000)\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES
    ${CMAKE_CURRENT_BINARY_DIR}/rig_calibration_test_properties.cmake)
endif()
tp_test(NAME calib_report_test SRCS calib_report_test.cc DEPS tp_calib tp_datasets)
if(TP_BUILD_TESTS)
  add_test(NAME tp_calibrate_cli
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tp_calibrate_cli_test.sh $<TARGET_FILE:tp_calibrate> ${TP_DEFAULT_DATASETS_DIR})
  set_tests_properties(tp_calibrate_cli PROPERTIES SKIP_RETURN_CODE 77)
endif()
if(TP_BUILD_TESTS)
  add_test(NAME tp_acquire_cli
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tp_acquire_cli_test.sh $<TARGET_FILE:tp_acquire> $<TARGET_FILE:tp_synth>
    $<TARGET_FILE:tp_listen>)
  set_tests_properties(tp_acquire_cli PROPERTIES ENVIRONMENT "CYCLONEDDS_URI=file://${TP_LOOPBACK_DDS_CONFIG}")
endif()
# The local station end to end (issue 8): tp_acquire and a Station on loopback DDS, docking on the
# received model; a node killed and restarted; a corrupt head-camera frame. Renders its datasets
# once into the build folder (~20 s on 2 cores), then ~25 s for the three tests.
tp_test(NAME station_e2e_test SRCS station_e2e_test.cc DEPS tp_station)
if(TARGET station_e2e_test)
  add_dependencies(station_e2e_test tp_acquire tp_synth tp_replay)
  target_compile_definitions(station_e2e_test PRIVATE TP_ACQUIRE_BIN="$<TARGET_FILE:tp_acquire>"
    TP_SYNTH_BIN="$<TARGET_FILE:tp_synth>" TP_REPLAY_BIN="$<TARGET_FILE:tp_replay>" TP_E2E_DATA_DIR="${CMAKE_BINARY_DIR}/testdata/e2e")
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/station_e2e_test_properties.cmake
    "set_tests_properties(StationEndToEnd.NodeAndStationOnLoopbackDockTheLaptop
       StationEndToEnd.NodeDeathKeepsTheModelAndTheStationReconnects
       StationEndToEnd.CorruptHeadCameraFrameIsSkippedAndCounted
       StationEndToEnd.TwoStationsShareTheModelPlayedByTpReplay PROPERTIES LABELS e2e TIMEOUT 300 RUN_SERIAL TRUE)\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES
    ${CMAKE_CURRENT_BINARY_DIR}/station_e2e_test_properties.cmake)
endif()
if(TP_BUILD_TESTS)
  add_test(NAME tp_eval_stereo_cli
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tp_eval_stereo_cli_test.sh $<TARGET_FILE:tp_eval_stereo> ${TP_DEFAULT_DATASETS_DIR})
  set_tests_properties(tp_eval_stereo_cli PROPERTIES SKIP_RETURN_CODE 77)
endif()
# The layering rule (issue 12): no library includes a header of a higher layer.
if(TP_BUILD_TESTS)
  add_test(NAME check_layers COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/check_layers.sh)
endif()
# Missing data is a skip for a user and a failure in CI (TP_REQUIRE_DATASETS=1), for gtests and shell
# tests alike.
if(TP_BUILD_TESTS)
  add_test(NAME require_datasets
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/require_datasets_test.sh $<TARGET_FILE:datasets_tests>
            ${CMAKE_CURRENT_SOURCE_DIR}/tp_eval_stereo_cli_test.sh $<TARGET_FILE:tp_eval_stereo>)
endif()
