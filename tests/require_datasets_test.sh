#!/usr/bin/env bash
# Missing third-party data: a user's run skips (naming TP_DATASETS), CI's run (TP_REQUIRE_DATASETS=1)
# fails, naming what is missing. Checked on a gtest (the Middlebury tests) and on a shell test.
# Usage: require_datasets_test.sh DATASETS_TESTS TP_EVAL_STEREO_CLI_TEST.SH TP_EVAL_STEREO
set -u
gtest=$1
shell_test=$2
ev=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
none="$tmp/no_datasets_here"

# gtest, user: skipped, exit 0, the message names the variable and the folder.
TP_DATASETS="$none" TP_REQUIRE_DATASETS= "$gtest" --gtest_filter='Middlebury.Tsukuba*' > "$tmp/user.txt" 2>&1 ||
  fail "skipping run exited $?: $(cat "$tmp/user.txt")"
grep -q "SKIPPED" "$tmp/user.txt" || fail "not reported as skipped: $(cat "$tmp/user.txt")"
grep -q "set TP_DATASETS" "$tmp/user.txt" || fail "skip does not name TP_DATASETS"
grep -q "$none" "$tmp/user.txt" || fail "skip does not name the folder searched"
# gtest, CI: failed, naming the data set.
TP_DATASETS="$none" TP_REQUIRE_DATASETS=1 "$gtest" --gtest_filter='Middlebury.Tsukuba*' > "$tmp/ci.txt" 2>&1 &&
  fail "a required data set that is missing passed: $(cat "$tmp/ci.txt")"
grep -q "FAILED" "$tmp/ci.txt" || fail "not reported as failed"
grep -q "middlebury2001_tsukuba_venus/tsukuba' not found" "$tmp/ci.txt" || fail "failure does not name the data set"
grep -q "TP_REQUIRE_DATASETS=1" "$tmp/ci.txt" || fail "failure does not say why it is not a skip"

# Shell test, user: exit 77 (ctest's SKIP_RETURN_CODE); CI: exit 1.
TP_DATASETS="$none" TP_REQUIRE_DATASETS= bash "$shell_test" "$ev" "$none" > "$tmp/sh_user.txt" 2>&1
code=$?
[ $code -eq 77 ] || fail "shell test without its data exited $code, expected 77: $(cat "$tmp/sh_user.txt")"
TP_DATASETS="$none" TP_REQUIRE_DATASETS=1 bash "$shell_test" "$ev" "$none" > "$tmp/sh_ci.txt" 2>&1
code=$?
[ $code -eq 1 ] || fail "shell test without its data in CI mode exited $code, expected 1"
grep -q "TP_REQUIRE_DATASETS=1" "$tmp/sh_ci.txt" || fail "shell failure does not name TP_REQUIRE_DATASETS"
echo "require_datasets: all checks passed"
