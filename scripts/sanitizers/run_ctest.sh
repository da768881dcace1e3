#!/usr/bin/env bash
# Runs ctest in a sanitizer build with the project's sanitizer options and suppressions
# (issue 17 part 2; `make test-asan`, `make test-tsan`).
#
#   scripts/sanitizers/run_ctest.sh asan BUILD_DIR [ctest args...]   the whole suite
#   scripts/sanitizers/run_ctest.sh tsan BUILD_DIR [ctest args...]   the threaded parts (TSAN_TESTS)
#   scripts/sanitizers/run_ctest.sh tsan-targets                     the targets those tests need
#
# Every sanitizer report fails the test it happens in (halt_on_error=1; the build also uses
# -fno-sanitize-recover=all). Suppressions (*.supp here) name third-party code only, each with its
# reason.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)

# The threaded parts: the acquisition node (TriplePipelineTest.Node*), the subscriber and the
# node's DDS sink (DdsTransport.*, dead nodes), the station's hand-offs (scene model -> model
# builder -> haptic loop, the station end to end) and the haptic model exchange (ModelExchange,
# RtLoop).
TSAN_TESTS='TriplePipelineTest\.Node|DdsTransport\.|KilledOrStopped|ModelExchangeTest|RtLoopTest|ModelBuilderTest|SceneModelTest|StationEndToEnd'
TSAN_TARGETS='acquisition_tests transport_dds_tests haptic_ctrl_tests station_stage_tests station_tests station_e2e_test'

mode=${1:?usage: run_ctest.sh asan|tsan BUILD_DIR [ctest args] | tsan-targets}
if [[ "$mode" == tsan-targets ]]; then
  echo "$TSAN_TARGETS"
  exit 0
fi
build=${2:?usage: run_ctest.sh asan|tsan BUILD_DIR [ctest args]}
shift 2

case "$mode" in
  asan)
    export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:print_stacktrace=1:abort_on_error=0:detect_stack_use_after_return=0:strict_string_checks=1:check_initialization_order=1"
    export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=$HERE/ubsan.supp"
    export LSAN_OPTIONS="suppressions=$HERE/lsan.supp:print_suppressions=0"
    filter=()
    ;;
  tsan)
    export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:history_size=4:suppressions=$HERE/tsan.supp"
    export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
    filter=(-R "$TSAN_TESTS")
    ;;
  *)
    echo "run_ctest.sh: unknown mode '$mode' (asan, tsan or tsan-targets)" >&2
    exit 2
    ;;
esac
cd "$build"
# Instrumented code is 2-15x slower: the suite's timeouts are scaled (ctest --timeout-multiplier
# is not in cmake 3.25; the e2e tests set their own 300 s).
exec ctest --output-on-failure --timeout 1500 "${filter[@]}" "$@"
