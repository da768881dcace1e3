#!/usr/bin/env bash
# Runs the benchmark programs and writes their JSON to out/bench/ (make bench).
# Usage: scripts/bench.sh BUILD_DIR
set -euo pipefail
build=${1:-build}
out=out/bench
mkdir -p "$out"
for b in "$build"/bin/*_benchmark; do
  name=$(basename "$b")
  echo "[bench] $name -> $out/$name.json"
  "$b" --benchmark_format=console --benchmark_out="$out/$name.json" --benchmark_out_format=json \
       --benchmark_repetitions="${BENCH_REPETITIONS:-3}" --benchmark_report_aggregates_only=true
done
