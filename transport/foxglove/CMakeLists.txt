# Live view over the Foxglove WebSocket protocol (issue 18 part 5): an RFC 6455 server on POSIX
# sockets (websocket.h; Debian's websocketpp needs Boost.Asio and has no bounded per-client
# queue), the Foxglove protocol on top (foxglove_server.h), the station's FoxgloveLiveView and the
# DDS bridge behind tp_foxglove (apps/tp_foxglove).
tp_library(NAME tp_foxglove_live
  SRCS websocket.cc foxglove_server.cc foxglove_live_view.cc dds_foxglove_bridge.cc
  DEPS tp_transport opencv_imgcodecs opencv_imgproc)
# No Python, no DDS: RFC 6455 known bytes, the server through a raw client, the live view's
# channels and bad input (~2 s).
tp_test(NAME transport_foxglove_tests SRCS foxglove_server_test.cc foxglove_live_view_test.cc
  DEPS tp_foxglove_live)
# Loopback DDS: the bridge from a node's and a station's topics to a client, and tp_foxglove's
# exit codes (~3 s).
tp_test(NAME transport_foxglove_dds_tests SRCS dds_foxglove_bridge_test.cc DEPS tp_foxglove_live)
if(TARGET transport_foxglove_dds_tests)
  add_dependencies(transport_foxglove_dds_tests tp_foxglove)
  target_compile_definitions(transport_foxglove_dds_tests PRIVATE
    TP_FOXGLOVE="$<TARGET_FILE:tp_foxglove>")
endif()

# The independent client (foxglove_client.py: websockets + mcap-ros2-support, in the venv that the
# ros2_py_readers_setup fixture makes, transport/CMakeLists.txt); skipped without it, failed with
# TP_REQUIRE_DATASETS=1.
if(TP_BUILD_TESTS)
  add_executable(transport_foxglove_interop_tests foxglove_interop_test.cc)
  target_link_libraries(transport_foxglove_interop_tests PRIVATE tp_foxglove_live tp_test_support
    GTest::gtest_main)
  set_target_properties(transport_foxglove_interop_tests PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_compile_definitions(transport_foxglove_interop_tests PRIVATE
    TP_PYENV_PYTHON="${TP_PYENV_DIR}/bin/python"
    TP_FOXGLOVE_CLIENT="${CMAKE_CURRENT_SOURCE_DIR}/foxglove_client.py")
  gtest_discover_tests(transport_foxglove_interop_tests WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "CYCLONEDDS_URI=file://${TP_LOOPBACK_DDS_CONFIG}"
    FIXTURES_REQUIRED ros2_py_readers TIMEOUT 120)
endif()
