#!/usr/bin/env bash
# Command-line contract of tp_acquire: --help, exit codes, errors naming the file or triple, and a
# short run on a rendered docking dataset with one corrupt frame (skipped and counted, not fatal)
# that writes the background and the changed regions as PLY files.
# Usage: tp_acquire_cli_test.sh PATH_TO_TP_ACQUIRE PATH_TO_TP_SYNTH
set -u
acquire=$1
synth=$2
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
echo "tp_acquire CLI: all checks passed"
