# A synthetic local user on tp_user_state (issue 19): for tp_remote_view, the stations and tests.
tp_binary(NAME tp_user_sim SRCS tp_user_sim.cc DEPS tp_user_state)
