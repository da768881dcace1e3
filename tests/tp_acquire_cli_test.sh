#!/usr/bin/env bash
# Command-line contract of tp_acquire: --help, exit codes, errors naming the file or triple, and a
# short run on a rendered docking dataset with one corrupt frame (skipped and counted, not fatal)
# that writes the background and the changed regions as PLY files.
# Then the same run published over Cyclone DDS (loopback, a partition of its own) to tp_listen:
# the rig, the background and the regions arrive, nothing is rejected. With --ros2, the ROS 2 topics
# reach tp_ros2_echo (next to tp_listen) and decode.
# Usage: tp_acquire_cli_test.sh PATH_TO_TP_ACQUIRE PATH_TO_TP_SYNTH PATH_TO_TP_LISTEN
set -u
acquire=$1
synth=$2
listen=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$acquire" --help > "$tmp/help.txt" || fail "--help exited $?"
for flag in --dataset --scene --publish --ply --triples --mode --record; do
  grep -q -- "$flag" "$tmp/help.txt" || fail "--help does not list $flag"
done
"$acquire" --bogus > /dev/null 2>&1; code=$?
[ $code -eq 2 ] || fail "unknown flag exited $code, expected 2"
"$acquire" --dataset a --scene b > /dev/null 2>&1; code=$?
[ $code -eq 2 ] || fail "two sources exited $code, expected 2"
"$acquire" --dataset "$tmp/none" > /dev/null 2> "$tmp/err.txt"; code=$?
[ $code -eq 3 ] || fail "missing dataset exited $code, expected 3"
grep -q "$tmp/none" "$tmp/err.txt" || fail "error does not name the dataset: $(cat "$tmp/err.txt")"

# Nine frames of the docking scene: the arm enters the reference views at frame 5.
"$synth" --out "$tmp/synth" --frames 9 --no-depth --no-masks --quiet docking_remote || fail "tp_synth exited $?"
ds="$tmp/synth/docking_remote"
"$acquire" --dataset "$ds" --triples t9 --quiet > /dev/null 2> "$tmp/err2.txt"; code=$?
[ $code -eq 3 ] || fail "unknown triple exited $code, expected 3"
grep -q "t9" "$tmp/err2.txt" || fail "error does not name the triple: $(cat "$tmp/err2.txt")"

# A corrupt frame: truncate one partner image of frame 7.
head -c 100 "$ds/cam2/image/000007.png" > "$tmp/trunc.png" && cp "$tmp/trunc.png" "$ds/cam2/image/000007.png"
"$acquire" --dataset "$ds" --triples t0 --ply "$tmp/ply" --stats-json "$tmp/stats.json" --quiet \
  || fail "run exited $?"
[ -s "$tmp/ply/background_t0.ply" ] || fail "no background PLY"
ls "$tmp/ply"/t0_f*_r*.ply > /dev/null 2>&1 || fail "no region PLY files"
grep -q '"frames_read": 8' "$tmp/stats.json" || fail "expected 8 frame sets read (one skipped): $(cat "$tmp/stats.json")"
grep -q '"source_skipped": 1' "$tmp/stats.json" || fail "the corrupt frame was not counted: $(cat "$tmp/stats.json")"
grep -q '000007.png' "$tmp/stats.json" || fail "the skip reason does not name the file: $(cat "$tmp/stats.json")"

# Recording what it sees: a dataset of the frame sets read (the corrupt one is not among them).
"$acquire" --dataset "$ds" --triples t0 --frames 3 --record "$tmp/rec" --no-background --quiet || fail "recording exited $?"
grep -q "^num_frames: 3" "$tmp/rec/dataset.yaml" || fail "recorded dataset.yaml: $(cat "$tmp/rec/dataset.yaml")"
[ -s "$tmp/rec/cam6/image/000002.png" ] || fail "recorded frames missing: $(ls -R "$tmp/rec" | head)"

part="tp_acquire_cli_$$"
# The listener runs until the publisher is done (plus 2 s for the last samples), not for a fixed
# time: under the full suite's load the background once arrived 7.2 s after the listener started.
"$listen" --partition "$part" --duration 0 --json --quiet > "$tmp/listen.json" 2> "$tmp/listen.err" &
lpid=$!
sleep 1
"$acquire" --dataset "$ds" --triples t0 --publish --partition "$part" --quiet --stats-json "$tmp/pub.json" \
  || fail "publishing run exited $?"
sleep 2
kill -INT $lpid 2>/dev/null || true
wait $lpid || fail "tp_listen exited $?: $(cat "$tmp/listen.err")"
/usr/bin/python3 - "$tmp/listen.json" "$tmp/pub.json" <<'PY' || fail "DDS checks: $(cat "$tmp/listen.json")"
import json, sys
got = json.load(open(sys.argv[1]))
pub = json.load(open(sys.argv[2]))
assert got["rig_s"] > 0 and got["background_s"] > 0, "rig or background missing"
assert all(v == 0 for v in got["rejected"].values()), got["rejected"]
sent = pub["triples"][0]["regions"]
assert sent > 0 and 0 < got["sources"]["t0"]["regions"] <= sent, (sent, got["sources"])
assert got["in_scene"] >= 1
PY
# ROS 2 topics (--ros2, issue 18): tp_ros2_echo (built next to tp_listen) takes the raw CDR on the ROS 2
# DDS names and decodes it with our ROS 2 types: one PointCloud2 per region sent, the background,
# /tf_static with world -> every rig camera, and each camera's CameraInfo; none fails to decode.
"$acquire" --dataset "$ds" --ros2 --ros2-partition 'bad*' --quiet > /dev/null 2> "$tmp/err3.txt"; code=$?
[ $code -eq 3 ] || fail "a wildcard ROS 2 partition exited $code, expected 3"
grep -q "'partition' = 'bad\*'" "$tmp/err3.txt" || fail "error does not name the partition: $(cat "$tmp/err3.txt")"
echo_bin="$(dirname "$listen")/tp_ros2_echo"
[ -x "$echo_bin" ] || fail "$echo_bin not built (cmake --build BUILD --target tp_ros2_echo)"
rpart="tp_acquire_cli_ros2_$$"
# The echo listens until told to stop (SIGTERM, 2 s after tp_acquire is done; 120 s at most).
"$echo_bin" --partition "$rpart" --duration 120 --json > "$tmp/echo.json" 2> "$tmp/echo.err" &
epid=$!
for _ in $(seq 600); do grep -q listening "$tmp/echo.err" && break; sleep 0.1; done
grep -q listening "$tmp/echo.err" || fail "tp_ros2_echo did not start listening within 60 s: $(cat "$tmp/echo.err")"
"$acquire" --dataset "$ds" --triples t0 --ros2 --ros2-partition "$rpart" --quiet --stats-json "$tmp/ros2.json" \
  || fail "--ros2 run exited $?"
sleep 2
kill -TERM $epid
wait $epid || fail "tp_ros2_echo exited $?: $(cat "$tmp/echo.err")"
/usr/bin/python3 - "$tmp/echo.json" "$tmp/ros2.json" "$ds/rig.yaml" <<'PY' || fail "ROS 2 checks: $(cat "$tmp/echo.json")"
import json, re, sys
got = json.load(open(sys.argv[1]))
run = json.load(open(sys.argv[2]))
cams = re.findall(r"^\s*-?\s*name:\s*(cam\w+)", open(sys.argv[3]).read(), re.M)
assert len(cams) == 7, cams
t = got["topics"]
assert got["decode_errors"] == 0, got["decode_errors"]
sent = run["triples"][0]["regions"]
pts = t["/tp/scene/points"]
assert pts["dds_topic"] == "rt/tp/scene/points" and pts["dds_type"] == "sensor_msgs::msg::dds_::PointCloud2_", pts
# Every region became one message; on a loaded machine a lapsed lease can lose some on the way.
assert sent > 0 and run["ros2"]["clouds_written"] == sent, (sent, run["ros2"])
assert 0 < pts["count"] <= sent, (sent, pts["count"])
assert pts["last"]["header"]["frame_id"] == "world" and pts["last"]["point_step"] == 16, pts["last"]
assert [f["name"] for f in pts["last"]["fields"]] == ["x", "y", "z", "rgb"], pts["last"]["fields"]
assert t["/tp/scene/background"]["count"] == 1, t["/tp/scene/background"]
st = t["/tf_static"]
assert st["dds_type"] == "tf2_msgs::msg::dds_::TFMessage_" and st["count"] >= 1, st
assert sorted(x["child_frame_id"] for x in st["last"]["transforms"]) == sorted(cams), st["last"]
assert all(x["header"]["frame_id"] == "world" for x in st["last"]["transforms"])
for c in cams:
    ci = t["/tp/%s/camera_info" % c]
    assert ci["count"] >= 1 and ci["last"]["header"]["frame_id"] == c and ci["last"]["width"] == 640, ci
assert run["ros2"]["regions_rejected"] == 0 and run["ros2"]["write_timeouts"] == 0, run["ros2"]
PY
echo "tp_acquire CLI: all checks passed"
