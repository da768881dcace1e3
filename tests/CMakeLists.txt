# Cross-module scenarios and end-to-end checks.
if(TP_BUILD_TESTS)
  add_test(NAME tp_synth_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tp_synth_cli_test.sh $<TARGET_FILE:tp_synth>)
endif()
