#!/usr/bin/env bash
# The main job (make demo). Today: render the synthetic docking scenario from the seven-camera rig
# and from the head camera, write the datasets, print a summary. Later issues extend this script
# until it runs the whole tele-presence session.
# Usage: scripts/demo.sh BUILD_DIR OUT_DIR
set -euo pipefail
build=${1:-build}
out=${2:-out/demo}
mkdir -p "$out"
echo "[demo] rendering the synthetic datasets into $out (about a minute on 2 cores)"
"$build/bin/tp_synth" --out "$out" --overwrite
echo "[demo] datasets:"
for d in "$out"/*/; do
  [ -f "$d/dataset.yaml" ] && echo "  $d  (preview: ${d}preview.png)"
done
echo "[demo] summary JSON: $out/synth_summary.json"
