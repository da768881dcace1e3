#!/usr/bin/env bash
# The remote patient of the surgical scenario (issue 16 part 2), rendered and reconstructed:
#   1. the head CT's skin and bone surfaces (tp_anatomy, triangle budget SURGERY_TRIANGLES, default
#      60000 per surface) into OUT/surgery_anatomy/ — the CT comes from $TP_DATASETS (default
#      ../shared/datasets) or scripts/get_ct.sh's route (Debian's invesalius-examples), as it is
#      third-party data (GPL-2) that the repository does not carry;
#   2. the scene file datasets/synthetic/scenes/surgery_remote.yaml copied to
#      OUT/surgery_remote.yaml, next to OUT/surgery_anatomy/, so that its relative mesh path
#      (`file: surgery_anatomy/skin.ply`) finds the skin;
#   3. the dataset OUT/surgery_remote/ rendered by tp_synth (seven cameras, 16 frame sets);
#   4. tp_acquire on it (all three triples, quality mode, the background and the changed regions
#      as PLY files in OUT/surgery_regions/, its report in OUT/surgery_acquire.json);
#   5. the measurement against ground truth (surgery_remote_tests' SurgeryRemote.DISABLED_MeasureRenderedDataset,
#      when built: coverage, accuracy, density, the changed region, and the CT's full skin
#      registered to the received points with TRE on the bone surface, ours and Open3D's when
#      BUILD/pyenv_open3d exists or SURGERY_PYTHON names a python with open3d) into
#      OUT/surgery_metrics.json.
# Usage: scripts/surgery_scene.sh BUILD_DIR OUT_DIR      (e.g. build out/surgery)
# Environment: TP_DATASETS, SURGERY_TRIANGLES, SURGERY_FRAMES (frame sets to render, default all),
# SURGERY_PYTHON.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build=${1:?usage: scripts/surgery_scene.sh BUILD_DIR OUT_DIR}
out=${2:?usage: scripts/surgery_scene.sh BUILD_DIR OUT_DIR}
triangles=${SURGERY_TRIANGLES:-60000}
frames=${SURGERY_FRAMES:-0}
mkdir -p "$out"

ct="${TP_DATASETS:-$root/../shared/datasets}/ct_head_invesalius/head_ct_0051.mha"
if [ ! -f "$ct" ]; then
  echo "[surgery] no CT at $ct (TP_DATASETS); getting it with scripts/get_ct.sh"
  "$root/scripts/get_ct.sh" "$out/datasets"
  ct="$out/datasets/ct_head_invesalius/head_ct_0051.mha"
  export TP_DATASETS="$out/datasets"
fi

echo "[surgery] 1. skin and bone surfaces of $ct (budget $triangles triangles each)"
"$build/bin/tp_anatomy" --volume "$ct" --out "$out/surgery_anatomy" --max-triangles "$triangles"

echo "[surgery] 2. scene file $out/surgery_remote.yaml"
cp "$root/datasets/synthetic/scenes/surgery_remote.yaml" "$out/surgery_remote.yaml"

echo "[surgery] 3. rendering the dataset $out/surgery_remote"
frame_args=()
[ "$frames" -gt 0 ] && frame_args=(--frames "$frames")
start=$SECONDS
"$build/bin/tp_synth" --out "$out" --overwrite --quiet ${frame_args[@]+"${frame_args[@]}"} "$out/surgery_remote.yaml"
echo "[surgery]    rendered in $((SECONDS - start)) s (tp_synth's summary above has the rate)"

echo "[surgery] 4. tp_acquire on it (t0 t1 t2, quality mode)"
rm -rf "$out/surgery_regions"
"$build/bin/tp_acquire" --dataset "$out/surgery_remote" --mode quality --ply "$out/surgery_regions" \
  --stats-json "$out/surgery_acquire.json" --quiet

measure="$build/tests/surgery_remote_tests"
# The Open3D peer of the registration (scripts/py_open3d.sh BUILD makes the venv; skipped without).
python=${SURGERY_PYTHON:-$build/pyenv_open3d/bin/python}
if [ -x "$measure" ]; then
  echo "[surgery] 5. measuring against ground truth -> $out/surgery_metrics.json"
  SURGERY_MEASURE_DATASET="$out/surgery_remote" SURGERY_MEASURE_SCENE="$out/surgery_remote.yaml" \
    SURGERY_MEASURE_REGIONS="$out/surgery_regions" SURGERY_MEASURE_CT="$ct" \
    SURGERY_MEASURE_OUT="$out/surgery_metrics.json" SURGERY_MEASURE_PYTHON="$python" \
    "$measure" --gtest_also_run_disabled_tests --gtest_filter='SurgeryRemote.DISABLED_MeasureRenderedDataset'
else
  echo "[surgery] 5. skipped: build surgery_remote_tests for the measurement"
fi
echo "[surgery] done: $out"
