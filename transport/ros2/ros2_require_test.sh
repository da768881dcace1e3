#!/usr/bin/env bash
# The project's skip/require rule for the ROS 2 interop tests' independent readers (issue 18):
# without them a user's run skips, naming what to run; CI's (TP_REQUIRE_DATASETS=1) fails.
#  - the gtest with its venv missing: SKIPPED (exit 0) / FAILED (exit 1), naming py_readers.sh;
#  - scripts/py_readers.sh when pip cannot reach its index: exit 77 / exit 1, saying why.
# Usage: ros2_require_test.sh TRANSPORT_ROS2_INTEROP_TESTS PY_READERS_SH
set -u
gtest=$1
readers=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
none="$tmp/no_venv/bin/python"

TP_PY_READERS="$none" TP_REQUIRE_DATASETS= "$gtest" --gtest_filter='Ros2Samples.*' > "$tmp/user.txt" 2>&1 ||
  fail "skipping run exited $?: $(cat "$tmp/user.txt")"
grep -q "SKIPPED" "$tmp/user.txt" || fail "not reported as skipped: $(cat "$tmp/user.txt")"
grep -q "$none is missing or incomplete; run scripts/py_readers.sh" "$tmp/user.txt" || fail "skip does not say what to run"
TP_PY_READERS="$none" TP_REQUIRE_DATASETS=1 "$gtest" --gtest_filter='Ros2Samples.*' > "$tmp/ci.txt" 2>&1 &&
  fail "missing readers passed in CI mode: $(cat "$tmp/ci.txt")"
grep -q "FAILED" "$tmp/ci.txt" || fail "not reported as failed"
grep -q "TP_REQUIRE_DATASETS=1" "$tmp/ci.txt" || fail "failure does not say why it is not a skip"

# pip with an index nobody listens on (port 9, discard): the network is unreachable.
export PIP_INDEX_URL=http://127.0.0.1:9/simple PIP_NO_CACHE_DIR=1
TP_REQUIRE_DATASETS= bash "$readers" "$tmp/b1" > "$tmp/r_user.txt" 2>&1
code=$?
[ $code -eq 77 ] || fail "py_readers.sh without network exited $code, expected 77: $(cat "$tmp/r_user.txt")"
grep -q "pip could not install rosbags==" "$tmp/r_user.txt" || fail "does not say what failed: $(cat "$tmp/r_user.txt")"
TP_REQUIRE_DATASETS=1 bash "$readers" "$tmp/b2" > "$tmp/r_ci.txt" 2>&1
code=$?
[ $code -eq 1 ] || fail "py_readers.sh without network in CI mode exited $code, expected 1"
grep -q "TP_REQUIRE_DATASETS=1" "$tmp/r_ci.txt" || fail "CI failure does not name TP_REQUIRE_DATASETS"
echo "ros2_require: all checks passed"
