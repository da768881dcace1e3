# Live view in Foxglove (issue 18 part 5): tp_foxglove bridges a DDS domain to the Foxglove
# WebSocket protocol (transport/foxglove/); tp_bench_foxglove measures the server (JSON).
tp_binary(NAME tp_foxglove SRCS tp_foxglove.cc DEPS tp_foxglove_live)
if(TP_BUILD_BENCHMARKS)
  tp_binary(NAME tp_bench_foxglove SRCS tp_bench_foxglove.cc DEPS tp_foxglove_live)
endif()
