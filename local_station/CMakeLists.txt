tp_library(NAME tp_local_station
  SRCS pose.cc npoint_pose.cc four_point_pose.cc pose_refine.cc fiducials.cc registration.cc overlay.cc site.cc
  DEPS tp_datasets Ceres::ceres opencv_core opencv_imgproc opencv_calib3d opencv_photo)
# The site files shipped with the project (local_station/site.h).
target_compile_definitions(tp_local_station PUBLIC TP_SITE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")

tp_test(NAME local_station_tests
  SRCS pose_test.cc npoint_pose_test.cc four_point_pose_test.cc pose_refine_test.cc fiducials_test.cc registration_test.cc overlay_test.cc
  DEPS tp_local_station)

tp_benchmark(NAME fiducials_benchmark SRCS fiducials_benchmark.cc DEPS tp_local_station)
tp_benchmark(NAME npoint_pose_benchmark SRCS npoint_pose_benchmark.cc DEPS tp_local_station opencv_calib3d)

# The station (issue 8): scene model, collision-model builder, haptic/vision/overlay loops over DDS,
# with the simulated arm and user of sim/ (tp_sim).
tp_library(NAME tp_station
  SRCS scene_model.cc voxel_mesh.cc station.cc session_plan.cc
  DEPS tp_local_station tp_haptic_ctrl tp_sim tp_transport opencv_videoio opencv_imgcodecs)
tp_test(NAME station_tests SRCS scene_model_test.cc voxel_mesh_test.cc site_test.cc DEPS tp_station)

# The live overlay (issue 14): the remote model as pieces in received colours, >= 60 Hz on one core.
target_sources(tp_local_station PRIVATE overlay_live.cc)
tp_test(NAME overlay_live_tests SRCS overlay_live_test.cc DEPS tp_local_station)
# voxel_mesh.cc (self-contained) compiled in, so the benchmark does not need tp_station's DDS stack.
tp_benchmark(NAME overlay_benchmark SRCS overlay_benchmark.cc voxel_mesh.cc DEPS tp_local_station)
# The incremental world model (issue 14, part 1): one piece per background and live region.
target_sources(tp_station PRIVATE world_model.cc)
tp_test(NAME world_model_tests SRCS world_model_test.cc DEPS tp_station)
tp_benchmark(NAME world_model_benchmark SRCS world_model_benchmark.cc DEPS tp_station)
# The station as stages (issue 14 part 6): model builder, pose predictor, overlay model, report;
# the haptic rig passed in (the simulated WAM and user by default). Each stage unit-tested alone.
target_sources(tp_station PRIVATE model_builder.cc pose_predictor.cc overlay_model.cc
  session_report.cc haptic_rig.cc)
tp_test(NAME station_stage_tests
  SRCS model_builder_test.cc pose_predictor_test.cc overlay_model_test.cc session_report_test.cc
  DEPS tp_station)
# Collaboration (issue 19): the other users' held objects as moving pieces (other_users.h), the
# user state published and taken by the station; the Foxglove live view (issue 18 part 5).
target_sources(tp_station PRIVATE other_users.cc)
target_link_libraries(tp_station PUBLIC tp_user_state tp_foxglove_live)
tp_test(NAME other_users_tests SRCS other_users_test.cc DEPS tp_station)
