#!/usr/bin/env bash
# Command-line contract of tp_calibrate: --help, exit codes, errors naming the images, and an
# intrinsics run on the real chessboard images (skipped with a message when TP_DATASETS lacks them).
# Usage: tp_calibrate_cli_test.sh PATH_TO_TP_CALIBRATE PATH_TO_DATASETS
set -u
cal=$1
data=${TP_DATASETS:-${2:-}}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$cal" --help > "$tmp/help.txt" || fail "--help exited $?"
grep -q "intrinsics" "$tmp/help.txt" || fail "--help does not list the subcommands"
"$cal" > /dev/null 2>&1; [ $? -eq 2 ] || fail "no subcommand should exit 2"
"$cal" bogus > /dev/null 2>&1; [ $? -eq 2 ] || fail "unknown subcommand should exit 2"
for sub in intrinsics stereo rig hand-eye; do
  "$cal" $sub --help > /dev/null || fail "$sub --help exited $?"
done
"$cal" intrinsics --board nine > /dev/null 2>&1; [ $? -eq 2 ] || fail "bad --board should exit 2"
printf 'not an image' > "$tmp/broken.png"
"$cal" intrinsics --out "$tmp/c.yaml" "$tmp/broken.png" > /dev/null 2> "$tmp/err.txt"; code=$?
[ $code -eq 3 ] || fail "unreadable image exited $code, expected 3"
grep -q "broken.png: cannot decode image" "$tmp/err.txt" || fail "error does not name the image: $(cat "$tmp/err.txt")"
"$cal" hand-eye --robot-from-tool "$tmp/none.txt" --cam-from-fiducials "$tmp/none2.txt" > /dev/null 2> "$tmp/err2.txt"
[ $? -eq 3 ] || fail "missing pose file should exit 3"
grep -q "none.txt" "$tmp/err2.txt" || fail "error does not name the pose file: $(cat "$tmp/err2.txt")"

board="$data/opencv_stereo_chessboard_9x6"
if [ -d "$board" ]; then
  "$cal" intrinsics --board 9x6 --square 0.025 --out "$tmp/left.yaml" --name left --json "$board"/left*.jpg \
    > "$tmp/left.json" 2> /dev/null || fail "intrinsics on real images exited $?"
  grep -q '"fx"' "$tmp/left.json" || fail "no JSON on stdout"
  [ -s "$tmp/left.yaml" ] && [ -s "$tmp/left.camera_info.yaml" ] || fail "camera files not written"
  grep -q "distortion_model: plumb_bob" "$tmp/left.camera_info.yaml" || fail "camera_info lacks plumb_bob"
else
  # ctest reports exit 77 as skipped (SKIP_RETURN_CODE); in CI (TP_REQUIRE_DATASETS=1) a failure.
  [ "${TP_REQUIRE_DATASETS:-}" = 1 ] && fail "$board not found (TP_REQUIRE_DATASETS=1)"
  echo "tp_calibrate CLI: real-image run skipped: $board not found; set TP_DATASETS"
  exit 77
fi
echo "tp_calibrate CLI: all checks passed"
