# Cross-module scenarios and end-to-end checks.
if(TP_BUILD_TESTS)
  add_test(NAME tp_synth_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tp_synth_cli_test.sh $<TARGET_FILE:tp_synth>)
endif()
tp_test(NAME rig_calibration_test SRCS rig_calibration_test.cc DEPS tp_calib tp_datasets)
# COLMAP on 21 rendered images: label it slow and give it time (applied after gtest discovery).
if(TP_BUILD_TESTS)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/rig_calibration_test_properties.cmake
    "set_tests_properties(RigCalibration.SyntheticSevenCameraRigFromThreeShots PROPERTIES LABELS slow TIMEOUT 600)\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES
    ${CMAKE_CURRENT_BINARY_DIR}/rig_calibration_test_properties.cmake)
endif()
tp_test(NAME calib_report_test SRCS calib_report_test.cc DEPS tp_calib tp_datasets)
if(TP_BUILD_TESTS)
  add_test(NAME tp_calibrate_cli
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tp_calibrate_cli_test.sh $<TARGET_FILE:tp_calibrate> ${TP_DEFAULT_DATASETS_DIR})
endif()
if(TP_BUILD_TESTS)
  add_test(NAME tp_acquire_cli
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tp_acquire_cli_test.sh $<TARGET_FILE:tp_acquire> $<TARGET_FILE:tp_synth>)
endif()
