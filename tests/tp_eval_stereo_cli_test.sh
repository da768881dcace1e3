#!/usr/bin/env bash
# Command-line contract of tp_eval_stereo: --help, exit codes, errors naming the file, and a pair-mode
# run on Middlebury Tsukuba (skipped, naming TP_DATASETS, when the data is absent) whose JSON has every
# method with its bad-pixel rates. Usage: tp_eval_stereo_cli_test.sh PATH_TO_TP_EVAL_STEREO DATASETS_DIR
set -u
ev=$1
datasets=${TP_DATASETS:-$2}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$ev" --help > "$tmp/help.txt" || fail "--help exited $?"
for flag in --left --right --third --gt --gt-scale --ndisp --mask --scene --suite --json; do
  grep -q -- "$flag" "$tmp/help.txt" || fail "--help does not list $flag"
done
"$ev" > /dev/null 2>&1; code=$?
[ $code -eq 2 ] || fail "no mode exited $code, expected 2"
"$ev" --suite "$tmp" --scene x.yaml > /dev/null 2>&1; code=$?
[ $code -eq 2 ] || fail "--suite with --scene exited $code, expected 2"
"$ev" --left "$tmp/nope.png" --right "$tmp/nope.png" --gt "$tmp/nope.png" > /dev/null 2> "$tmp/err.txt"; code=$?
[ $code -eq 3 ] || fail "missing image exited $code, expected 3"
grep -q "nope.png" "$tmp/err.txt" || fail "error does not name the file: $(cat "$tmp/err.txt")"

mb="$datasets/middlebury2001_tsukuba_venus/tsukuba"
if [ ! -d "$mb" ]; then
  # ctest reports exit 77 as skipped (SKIP_RETURN_CODE); in CI (TP_REQUIRE_DATASETS=1) a failure.
  [ "${TP_REQUIRE_DATASETS:-}" = 1 ] && fail "Middlebury data not found under $datasets (TP_REQUIRE_DATASETS=1)"
  echo "tp_eval_stereo CLI: Middlebury data not found under $datasets (set TP_DATASETS); pair run skipped"
  exit 77
fi
# Sizes that differ: the ground truth of another pair.
"$ev" --left "$mb/imL.png" --right "$mb/imR.png" --gt "$datasets/middlebury2001_tsukuba_venus/venus/groundtruth.png" \
  --gt-scale 8 --ndisp 16 --runs 1 --out "$tmp/out" > /dev/null 2> "$tmp/err2.txt"; code=$?
[ $code -eq 3 ] || fail "mismatched sizes exited $code, expected 3"
grep -q "groundtruth.png" "$tmp/err2.txt" || fail "error does not name the file: $(cat "$tmp/err2.txt")"
"$ev" --left "$mb/imL.png" --right "$mb/imR.png" --gt "$mb/groundtruth.png" --gt-scale 16 --ndisp 16 \
  --mask "$mb/nonocc.png" --runs 1 --out "$tmp/out" --json > "$tmp/out.json" || fail "pair run exited $?"
/usr/bin/python3 - "$tmp/out.json" "$tmp/out/eval_stereo.json" <<'PY' || fail "JSON checks: $(cat "$tmp/out.json")"
import json, sys
for path in sys.argv[1:]:
    methods = json.load(open(path))["methods"]
    for m in ("ours_fast", "ours_quality", "opencv_bm", "opencv_bm_checked", "opencv_sgbm",
              "opencv_sgbm_hh"):
        e = methods[m]
        assert 0 <= e["bad2"] <= e["bad1"] <= 100, (path, m, e)
        assert 0 < e["density"] <= 1, (path, m, e)
        assert e["bad2_missing_bad"] >= e["bad2"], (path, m, e)
        assert e["bad1_missing_bad"] >= e["bad2_missing_bad"], (path, m, e)
        # Filling can only turn missing pixels into good or bad ones.
        assert e["bad2_filled"] <= e["bad2_missing_bad"] + 1e-9, (path, m, e)
        assert e["bad2_filled"] <= e["bad1_filled"], (path, m, e)
    targets = json.load(open(path))["targets"]
    for t in ("fast_vs_better_bm", "quality_vs_better_sgbm"):
        assert len(targets[t]) == 7, (path, t, targets[t])
    curves = json.load(open(path))["curves"]
    for m in ("ours_fast", "ours_quality"):
        c = curves[m]
        assert len(c) == 20 and abs(c[-1][0] - methods[m]["density"]) < 1e-9, (path, m, c)
        assert abs(c[-1][1] - methods[m]["bad2"]) < 1e-9, (path, m, c)
PY
[ -s "$tmp/out/error_density.png" ] || fail "no error-against-density curve"
for m in ours_fast ours_quality opencv_bm opencv_bm_checked opencv_sgbm opencv_sgbm_hh; do
  [ -s "$tmp/out/$m.png" ] || fail "no disparity image for $m"
  [ -s "$tmp/out/${m}_errors.png" ] || fail "no error image for $m"
done
echo "tp_eval_stereo CLI: all checks passed"
