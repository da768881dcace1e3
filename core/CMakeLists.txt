tp_library(NAME tp_core SRCS check.cc cli.cc progress.cc yaml.cc DEPS Threads::Threads Eigen3::Eigen opencv_core)

if(TP_BUILD_TESTS)
  add_library(tp_test_support STATIC test_support.cc)
  target_include_directories(tp_test_support PUBLIC ${CMAKE_SOURCE_DIR})
  target_compile_definitions(tp_test_support PRIVATE
    TP_DEFAULT_DATASETS_DIR="${TP_DEFAULT_DATASETS_DIR}")
  target_link_libraries(tp_test_support PUBLIC tp_core GTest::gtest)
endif()

tp_test(NAME core_tests SRCS yaml_test.cc cli_test.cc DEPS tp_core)
