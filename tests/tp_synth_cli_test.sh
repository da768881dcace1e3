#!/usr/bin/env bash
# Command-line contract of tp_synth: --help, exit codes, a bad scene file named in the error, and a
# small render that a reader can open. Usage: tp_synth_cli_test.sh PATH_TO_TP_SYNTH
set -u
synth=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$synth" --help > "$tmp/help.txt" || fail "--help exited $?"
grep -q -- "--out DIR" "$tmp/help.txt" || fail "--help does not list --out"

"$synth" --bogus > /dev/null 2>&1; code=$?
[ $code -eq 2 ] || fail "unknown flag exited $code, expected 2"

printf 'name: broken\nfps: 10\nnum_frames: 2\nobjects:\n  - {name: a, id: 1, shape: sphere}\n' > "$tmp/broken.yaml"
"$synth" --out "$tmp/out" "$tmp/broken.yaml" > /dev/null 2> "$tmp/err.txt"; code=$?
[ $code -eq 3 ] || fail "bad scene exited $code, expected 3"
grep -q "broken.yaml: objects\[0\].shape" "$tmp/err.txt" || fail "error does not name file and field: $(cat "$tmp/err.txt")"

"$synth" --out "$tmp/out" no_such_scene > /dev/null 2> "$tmp/err2.txt"; code=$?
[ $code -eq 3 ] || fail "unknown scene exited $code, expected 3"
grep -q "no_such_scene" "$tmp/err2.txt" || fail "error does not name the scene"

"$synth" --out "$tmp/out" --frames 2 --quiet --json headcam_cube > "$tmp/summary.json" || fail "render exited $?"
grep -q '"frames": 2' "$tmp/summary.json" || fail "summary JSON lacks frames: 2: $(cat "$tmp/summary.json")"
ds="$tmp/out/headcam_cube"
grep -q "^num_frames: 2" "$ds/dataset.yaml" || fail "dataset.yaml does not say num_frames: 2"
for f in rig.yaml scene.yaml markers.yaml preview.png hmd/camera_info.yaml hmd/image/000001.png hmd/mask/000001.png \
         poses/hmd_from_cube.txt; do
  [ -s "$ds/$f" ] || fail "missing $f"
done
[ ! -e "$ds/hmd/depth" ] || fail "depth written although the scene lists no depth cameras"
[ "$(grep -vc '^#' "$ds/poses/hmd_from_cube.txt")" -eq 2 ] || fail "pose stream does not have 2 poses"

"$synth" --out "$tmp/out" --frames 2 --quiet headcam_cube > /dev/null 2> "$tmp/err3.txt"; code=$?
[ $code -eq 3 ] || fail "rendering into a non-empty dataset without --overwrite exited $code, expected 3"
echo "tp_synth CLI: all checks passed"
