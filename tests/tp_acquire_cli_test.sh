#!/usr/bin/env bash
# Command-line contract of tp_acquire: --help, exit codes, errors naming the file or triple, and a
# short run on a rendered docking dataset with one corrupt frame (skipped and counted, not fatal)
# that writes the background and the changed regions as PLY files.
# Then the same run published over Cyclone DDS (loopback, a partition of its own) to tp_listen:
# the rig, the background and the regions arrive, nothing is rejected.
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
"$listen" --partition "$part" --duration 7 --json --quiet > "$tmp/listen.json" 2> "$tmp/listen.err" &
lpid=$!
sleep 1
"$acquire" --dataset "$ds" --triples t0 --publish --partition "$part" --quiet --stats-json "$tmp/pub.json" \
  || fail "publishing run exited $?"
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
echo "tp_acquire CLI: all checks passed"
