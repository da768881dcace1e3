# tp_remote_view (issue 19 part 3): the local users drawn into a remote camera's rendered view.
tp_library(NAME tp_remote_view_draw SRCS remote_view.cc DEPS tp_user_state tp_calib opencv_imgproc)
tp_binary(NAME tp_remote_view SRCS tp_remote_view.cc DEPS tp_remote_view_draw tp_datasets)
# Projection against a hand derivation and OpenCV's projectPoints; the tool end to end (~3 s).
tp_test(NAME remote_view_tests SRCS remote_view_test.cc DEPS tp_remote_view_draw tp_datasets
  opencv_calib3d)
if(TARGET remote_view_tests)
  add_dependencies(remote_view_tests tp_remote_view)
  target_compile_definitions(remote_view_tests PRIVATE TP_REMOTE_VIEW="$<TARGET_FILE:tp_remote_view>")
endif()
