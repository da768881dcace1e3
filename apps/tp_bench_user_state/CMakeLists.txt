# tp_bench_user_state (issue 19 part 1): user-state latency on loopback against ddsperf; JSON.
if(TP_BUILD_BENCHMARKS)
  tp_binary(NAME tp_bench_user_state SRCS tp_bench_user_state.cc DEPS tp_user_state)
endif()
if(TP_BUILD_BENCHMARKS AND TP_BUILD_TESTS)
  # Bad input: a rate out of range is refused with the flag named (exit 3), before any measuring.
  add_test(NAME tp_bench_user_state_bad_rates COMMAND tp_bench_user_state --rates 100,0)
  set_tests_properties(tp_bench_user_state_bad_rates PROPERTIES
    PASS_REGULAR_EXPRESSION "tp_bench_user_state: error: --rates: 0 must lie in \\[1, 10000\\]")
endif()
