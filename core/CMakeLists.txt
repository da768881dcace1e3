find_package(nlohmann_json 3.10 REQUIRED)
tp_library(NAME tp_core SRCS check.cc cli.cc progress.cc yaml.cc stats.cc json.cc subprocess.cc
  DEPS Threads::Threads Eigen3::Eigen opencv_core nlohmann_json::nlohmann_json)

if(TP_BUILD_TESTS)
  add_library(tp_test_support STATIC test_support.cc)
  target_include_directories(tp_test_support PUBLIC ${CMAKE_SOURCE_DIR})
  target_compile_definitions(tp_test_support PRIVATE
    TP_DEFAULT_DATASETS_DIR="${TP_DEFAULT_DATASETS_DIR}")
  target_link_libraries(tp_test_support PUBLIC tp_core GTest::gtest)
endif()

tp_test(NAME core_tests SRCS yaml_test.cc cli_test.cc stats_json_test.cc subprocess_test.cc DEPS tp_core)

# The shared pieces of every report's JSON (distributions, samples, the writer): core/report_json.h.
target_sources(tp_core PRIVATE report_json.cc)
tp_test(NAME core_report_json_tests SRCS report_json_test.cc DEPS tp_core)
