# Cyclone DDS transport (issue 4): wire types, the region codec, QoS profiles, the loopback default,
# publishers and subscribers. Its tools (tp_listen, tp_publish_synthetic, tp_bench_transport) are in
# apps/ (the tests below that run them name those targets; CMake resolves them at generation).
find_package(CycloneDDS 0.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TP_ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(TP_LZ4 REQUIRED IMPORTED_TARGET liblz4)

# ros2_msgs.idl: ROS 2's own message types on the wire (issue 18, transport/ros2/).
idlc_generate(TARGET tp_transport_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/tp_transport.idl
  ${CMAKE_CURRENT_SOURCE_DIR}/idl/ros2_msgs.idl)

tp_library(NAME tp_region_codec SRCS region_codec.cc synthetic_regions.cc
  DEPS tp_point_region tp_core PkgConfig::TP_ZSTD PkgConfig::TP_LZ4)
tp_test(NAME transport_codec_tests SRCS region_codec_test.cc DEPS tp_region_codec)
# The codec on regions the acquisition chain emits on the rendered docking scene (the test uses
# the acquisition layer as its fixture; tp_region_codec does not link it).
tp_test(NAME transport_codec_recorded_tests SRCS region_codec_recorded_test.cc
  DEPS tp_region_codec tp_acquisition)
tp_library(NAME tp_transport SRCS dds_participant.cc qos_profiles.cc dds_region_sink.cc region_subscriber.cc synthetic_rig.cc
  ros2/ros2_types.cc ros2/ros2_json.cc ros2/ros2_bridge.cc
  DEPS tp_region_codec tp_transport_idl tp_calib CycloneDDS::ddsc)
tp_test(NAME transport_dds_tests SRCS dds_transport_test.cc DEPS tp_transport)
if(TARGET transport_dds_tests)
  add_dependencies(transport_dds_tests tp_publish_synthetic)
  target_compile_definitions(transport_dds_tests PRIVATE TP_PUBLISH_SYNTHETIC="$<TARGET_FILE:tp_publish_synthetic>")
endif()
tp_benchmark(NAME transport_codec_benchmark SRCS region_codec_benchmark.cc DEPS tp_region_codec)
# Three network namespaces (root; skipped otherwise), ~10 s.
tp_test(NAME transport_multi_host_test SRCS multi_host_test.cc DEPS tp_core)
if(TARGET transport_multi_host_test)
  add_dependencies(transport_multi_host_test tp_publish_synthetic tp_listen)
  target_compile_definitions(transport_multi_host_test PRIVATE
    TP_PUBLISH_SYNTHETIC="$<TARGET_FILE:tp_publish_synthetic>" TP_LISTEN="$<TARGET_FILE:tp_listen>")
endif()
tp_test(NAME transport_tools_test SRCS tools_test.cc DEPS tp_point_region)
if(TARGET transport_tools_test)
  add_dependencies(transport_tools_test tp_publish_synthetic tp_listen)
  target_compile_definitions(transport_tools_test PRIVATE
    TP_PUBLISH_SYNTHETIC="$<TARGET_FILE:tp_publish_synthetic>" TP_LISTEN="$<TARGET_FILE:tp_listen>")
  if(TP_BUILD_BENCHMARKS)  # tp_bench_transport's bad-input exit codes (apps/CMakeLists.txt)
    add_dependencies(transport_tools_test tp_bench_transport)
    target_compile_definitions(transport_tools_test PRIVATE
      TP_BENCH_TRANSPORT="$<TARGET_FILE:tp_bench_transport>")
  endif()
endif()

# ROS 2 wire-compatible topics (issue 18): tp_ros2_echo (a ROS 2-free `ros2 topic echo` of our ROS 2
# topics), the wire-layout tests without Python, and the interop tests against independent readers
# (rosbags, mcap, mcap-ros2-support in a venv that scripts/py_readers.sh makes under the build folder).
tp_binary(NAME tp_ros2_echo SRCS ros2/tp_ros2_echo.cc DEPS tp_transport)
# tp_acquire_cli_test.sh runs tp_ros2_echo beside tp_acquire (found next to it in bin/); tp_acquire is
# defined later (apps/), so the build-order dependency is added once every directory is read.
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL add_dependencies tp_acquire tp_ros2_echo)
tp_test(NAME transport_ros2_tests SRCS ros2/ros2_types_test.cc DEPS tp_transport)
set(TP_PYENV_DIR "${CMAKE_BINARY_DIR}/pyenv")
if(TP_BUILD_TESTS)
  # Fixture: the venv with the independent readers (exit 77 = skipped: no network; with
  # TP_REQUIRE_DATASETS=1 it fails instead).
  add_test(NAME ros2_py_readers_setup
    COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/py_readers.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(ros2_py_readers_setup PROPERTIES FIXTURES_SETUP ros2_py_readers
    SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
if(TP_BUILD_TESTS)
  # Not tp_test: its gtest cases also need the fixture above.
  add_executable(transport_ros2_interop_tests ros2/ros2_interop_test.cc)
  target_link_libraries(transport_ros2_interop_tests PRIVATE tp_transport tp_test_support
    GTest::gtest_main)
  set_target_properties(transport_ros2_interop_tests PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_compile_definitions(transport_ros2_interop_tests PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    TP_PYENV_PYTHON="${TP_PYENV_DIR}/bin/python"
    TP_ROS2_PEER="${CMAKE_CURRENT_SOURCE_DIR}/ros2/ros2_peer.py")
  gtest_discover_tests(transport_ros2_interop_tests WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "CYCLONEDDS_URI=file://${TP_LOOPBACK_DDS_CONFIG}"
    FIXTURES_REQUIRED ros2_py_readers)
endif()
if(TP_BUILD_TESTS)
  add_test(NAME ros2_require_readers
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ros2/ros2_require_test.sh
      $<TARGET_FILE:transport_ros2_interop_tests> ${CMAKE_SOURCE_DIR}/scripts/py_readers.sh)
endif()

# MCAP recording and replay (issue 18 parts 3-4): transport/mcap/.
add_subdirectory(mcap)
# Live view over the Foxglove WebSocket protocol (issue 18 part 5): transport/foxglove/.
add_subdirectory(foxglove)

# User state (issue 19 part 1): each station's user (head, held object, contact force, status) on
# tp_user_state; transport/user_state.h. The liveliness test SIGKILLs a tp_user_sim child.
idlc_generate(TARGET tp_user_state_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/tp_user_state.idl)
tp_library(NAME tp_user_state SRCS user_state.cc DEPS tp_transport tp_user_state_idl tp_calib)
tp_test(NAME transport_user_state_tests SRCS user_state_test.cc DEPS tp_user_state)
if(TARGET transport_user_state_tests)
  add_dependencies(transport_user_state_tests tp_user_sim)
  target_compile_definitions(transport_user_state_tests PRIVATE TP_USER_SIM="$<TARGET_FILE:tp_user_sim>")
endif()
