#!/usr/bin/env bash
# Runs every libFuzzer harness (fuzz/fuzz_<name>, issue 17 part 1) for a set time, one after the
# other, and writes out/fuzz/summary.json. What `make fuzz` runs.
#
#   fuzz/run_fuzz.sh BUILD_DIR OUT_DIR [NAME...]     (default: every harness)
#   FUZZ_SECONDS   time per harness (default 600, the issue's 10 minutes; 60 for a quick run)
#   FUZZ_NICE      nice level of the fuzzers (default 10)
#   FUZZ_FORK=1    libFuzzer's -fork=1 -ignore_timeouts=1: go on past a timeout (a known hang of
#                  OpenCV's YAML parser, fuzz/known_issues/) instead of stopping at it; timeouts
#                  are still written to the artifacts and counted
#
# One fuzzing process per harness (no -jobs: the machines are small and shared).
# Per harness: the seed corpus fuzz/corpus/<name>/ is read, never written; new inputs go to
# OUT_DIR/corpus/<name>/, crashes (crash-, leak-, timeout-, oom-) to OUT_DIR/artifacts/<name>/.
# -timeout=1 makes any input over 1 s a failure; afterwards every input of the final corpus is run
# once more and the slowest is reported in ms (the issue's limit: 100 ms; this replay is
# instrumented with ASan+UBSan, so it overstates the time of the release build).
# Exit status: 0 when no harness found a crash, 1 otherwise.
set -uo pipefail
BUILD_DIR=${1:?usage: run_fuzz.sh BUILD_DIR OUT_DIR [NAME...]}
OUT_DIR=${2:?usage: run_fuzz.sh BUILD_DIR OUT_DIR [NAME...]}
shift 2
SECONDS_PER=${FUZZ_SECONDS:-600}
NICE=${FUZZ_NICE:-10}
mode_args=()
[[ "${FUZZ_FORK:-0}" == 1 ]] && mode_args=(-fork=1 -ignore_timeouts=1)
HERE=$(cd "$(dirname "$0")" && pwd)
NAMES=("$@")
if ((${#NAMES[@]} == 0)); then
  NAMES=(region_decode station_sample rig_yaml camera_info dataset_yaml timestamps pose_stream pfm
         ply scene site)
fi
mkdir -p "$OUT_DIR"
rows=()
failed=0
for name in "${NAMES[@]}"; do
  bin="$BUILD_DIR/fuzz/fuzz_$name"
  [[ -x "$bin" ]] || { echo "run_fuzz: $bin not built (cmake --build $BUILD_DIR --target fuzz_all)" >&2; exit 2; }
  seeds="$HERE/corpus/$name"
  work="$OUT_DIR/corpus/$name"
  art="$OUT_DIR/artifacts/$name"
  log="$OUT_DIR/$name.log"
  mkdir -p "$work" "$art"
  echo "[fuzz] $name: ${SECONDS_PER} s, seeds $(ls "$seeds" | wc -l) files, log $log"
  start=$(date +%s)
  ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0}" \
    nice -n "$NICE" "$bin" -max_total_time="$SECONDS_PER" -timeout=1 -rss_limit_mb=2048 \
    -max_len=65536 -print_final_stats=1 "${mode_args[@]}" \
    -artifact_prefix="$art/" "$work" "$seeds" > "$log" 2>&1
  rc=$?
  wall=$(($(date +%s) - start))
  # Replay the final corpus once, timing every input ("Executed FILE in N ms").
  replay="$OUT_DIR/$name.replay.log"
  find "$work" "$seeds" -type f -print0 | xargs -0 -n 500 nice -n "$NICE" "$bin" -timeout=1 > "$replay" 2>&1
  rows+=("$(python3 - "$name" "$log" "$replay" "$art" "$work" "$rc" "$wall" "$SECONDS_PER" <<'PY'
import json, os, re, sys
name, log, replay, art, work, rc, wall, budget = sys.argv[1:]
text = open(log, errors="replace").read()
# "#N\tNEW cov: ..." (one process) or "#N: cov: ... exec/s E ..." (-fork).
status = [l for l in text.splitlines() if re.match(r"#\d+[:\s]", l) and "cov:" in l]
fork = bool(status) and re.match(r"#\d+:", status[-1]) is not None
def field(line, key):
    m = re.search(re.escape(key) + r":?\s*(\d+)", line)
    return int(m.group(1)) if m else None
last = status[-1] if status else ""
stats = dict(re.findall(r"stat::(\w+):\s*(\d+)", text))
execs = int(stats.get("number_of_executed_units", 0)) or (int(re.match(r"#(\d+)", last).group(1)) if last else 0)
crashes = sorted(f for f in os.listdir(art) if f.split("-")[0] in ("crash", "leak", "timeout", "oom", "slow"))
slow_ms, slow_file = 0, ""
for m in re.finditer(r"Executed (\S+) in (\d+) ms", open(replay, errors="replace").read()):
    if int(m.group(2)) >= slow_ms:
        slow_ms, slow_file = int(m.group(2)), os.path.basename(m.group(1))
print(json.dumps({
    "name": name, "mode": "fork, timeouts ignored" if fork else "one process",
    "seconds": int(wall), "seconds_requested": int(budget),
    "executions": execs,
    "exec_per_s": int(stats.get("average_exec_per_sec", 0)) or (field(last, "exec/s") or 0),
    "cov_edges": field(last, "cov"), "features": field(last, "ft"),
    "corpus_files": len(os.listdir(work)), "corpus_units": field(last, "corp"),
    "peak_rss_mb": int(stats.get("peak_rss_mb", 0)), "crashes": len(crashes),
    "crash_files": crashes, "slowest_ms": slow_ms, "slowest_input": slow_file,
    "fuzzer_exit": int(rc)}))
PY
)")
  echo "[fuzz] $name: ${rows[-1]}"
  if ! python3 -c "import json,sys; sys.exit(json.loads(sys.argv[1])['crashes'] > 0)" "${rows[-1]}"; then
    failed=1
  fi
done
python3 - "$OUT_DIR/summary.json" "${rows[@]}" <<'PY'
import json, sys
harnesses = [json.loads(r) for r in sys.argv[2:]]
summary = {"tool": "libFuzzer (clang-14, -fsanitize=fuzzer,address,undefined)",
           "harnesses": harnesses,
           "total_crashes": sum(h["crashes"] for h in harnesses),
           "slowest_ms": max((h["slowest_ms"] for h in harnesses), default=0)}
tmp = sys.argv[1] + ".tmp"
with open(tmp, "w") as f:
    json.dump(summary, f, indent=2)
    f.write("\n")
import os; os.replace(tmp, sys.argv[1])
print(json.dumps(summary, indent=2))
PY
echo "[fuzz] summary: $OUT_DIR/summary.json"
exit $failed
