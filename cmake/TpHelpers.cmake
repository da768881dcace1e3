# One-line helpers so adding a library, binary, test or benchmark is one call.
#
#   tp_library(NAME tp_calib SRCS a.cc b.cc DEPS tp_core Eigen3::Eigen)
#   tp_binary(NAME tp_synth SRCS tp_synth.cc DEPS tp_datasets)
#   tp_test(NAME camera_test SRCS camera_test.cc DEPS tp_calib)
#   tp_benchmark(NAME render_benchmark SRCS render_benchmark.cc DEPS tp_datasets)
#
# Tests are registered with ctest through gtest_discover_tests; they run with CYCLONEDDS_URI set to
# the loopback-only DDS configuration, and are compiled with TP_SOURCE_DIR (the repository root).

set(TP_LOOPBACK_DDS_CONFIG "${CMAKE_SOURCE_DIR}/transport/config/loopback.xml")

function(tp_library)
  cmake_parse_arguments(A "" "NAME" "SRCS;DEPS" ${ARGN})
  add_library(${A_NAME} ${A_SRCS})
  target_include_directories(${A_NAME} PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(${A_NAME} PUBLIC ${A_DEPS})
endfunction()

function(tp_binary)
  cmake_parse_arguments(A "" "NAME" "SRCS;DEPS" ${ARGN})
  add_executable(${A_NAME} ${A_SRCS})
  target_link_libraries(${A_NAME} PRIVATE ${A_DEPS})
endfunction()

function(tp_test)
  if(NOT TP_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(A "" "NAME" "SRCS;DEPS" ${ARGN})
  add_executable(${A_NAME} ${A_SRCS})
  target_link_libraries(${A_NAME} PRIVATE ${A_DEPS} tp_test_support GTest::gtest_main GTest::gmock)
  set_target_properties(${A_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${A_NAME}
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    DISCOVERY_TIMEOUT 60
    # One variable only: gtest_discover_tests splits a list-valued ENVIRONMENT and keeps the first.
    # The source folder reaches tests as the compile definition TP_SOURCE_DIR instead.
    PROPERTIES ENVIRONMENT "CYCLONEDDS_URI=file://${TP_LOOPBACK_DDS_CONFIG}")
  target_compile_definitions(${A_NAME} PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endfunction()

function(tp_benchmark)
  if(NOT TP_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(A "" "NAME" "SRCS;DEPS" ${ARGN})
  add_executable(${A_NAME} ${A_SRCS})
  target_link_libraries(${A_NAME} PRIVATE ${A_DEPS} benchmark::benchmark)
endfunction()
