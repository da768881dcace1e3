#!/usr/bin/env bash
# clang-tidy over the project's own sources with the checks of .clang-tidy, every warning an error.
# Findings in generated code (the IDL types under BUILD_DIR) are not the project's and are dropped.
# Usage: scripts/lint.sh [BUILD_DIR] [FILE...]   (default: build; all C++ sources tracked by git,
#        generated IDL code excluded). Needs BUILD_DIR/compile_commands.json (make configure).
# Exit codes: 0 clean, 1 findings, 2 usage (no compile database, clang-tidy missing).
set -uo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
shift || true
if [[ ! -f "$build/compile_commands.json" ]]; then
  echo "lint: $build/compile_commands.json not found; run 'make configure' first" >&2
  exit 2
fi
command -v run-clang-tidy >/dev/null || { echo "lint: run-clang-tidy not found (apt install clang-tidy)" >&2; exit 2; }
if (($#)); then
  files=("$@")
else
  mapfile -t files < <(git ls-files '*.cc')
fi
# run-clang-tidy takes regular expressions of files; anchor each path.
regex=()
for f in "${files[@]}"; do regex+=("$(pwd)/${f//./\\.}\$"); done
echo "lint: clang-tidy on ${#files[@]} files with $(nproc) jobs" >&2
out=$(mktemp)
run-clang-tidy -quiet -p "$build" -j "$(nproc)" "${regex[@]}" > "$out" 2>&1
build_abs=$(cd "$build" && pwd)
# No colours; one line per finding; generated code dropped.
findings=$(sed -E 's/\x1b\[[0-9;]*m//g' "$out" | grep -E "^/.*: (warning|error): " | grep -v "^$build_abs/" | sort -u)
if ! grep -q "clang-tidy" "$out"; then
  cat "$out" >&2
  rm -f "$out"
  echo "lint: run-clang-tidy did not run" >&2
  exit 2
fi
rm -f "$out"
n=0
[[ -n "$findings" ]] && n=$(wc -l <<< "$findings")
[[ -n "$findings" ]] && echo "$findings"
if ((n > 0)); then
  echo "lint: $n findings" >&2
  exit 1
fi
echo "lint: clean" >&2
