#!/usr/bin/env bash
# Developer-side peer for the CT registration benchmark (issue 16 part 3): a Python venv under the
# build folder with Open3D (PyPI `open3d-cpu`, falling back to `open3d`) and numpy, at pinned
# versions. tp_bench_registration runs scripts/open3d_register.py with this venv's python.
#
# Usage: scripts/py_open3d.sh BUILD_DIR        -> BUILD_DIR/pyenv_open3d/bin/python
# Idempotent: a venv that already has the pinned version is kept (no network needed then).
# Exit codes: 0 ready; 77 pip could not install (no network, no venv module), unless
# TP_REQUIRE_DATASETS=1, then 1.
set -u
build=${1:?usage: py_open3d.sh BUILD_DIR}
venv="$build/pyenv_open3d"
stamp="$venv/.tp_open3d_ok"
pins=(open3d-cpu==0.19.0)
fallback=(open3d==0.19.0)
py=${TP_PYTHON:-/usr/bin/python3}  # Debian's (python3-venv, scripts/install_deps.sh)
[ -x "$py" ] || py=python3

missing() {
  echo "py_open3d: $*" >&2
  if [ "${TP_REQUIRE_DATASETS:-}" = "1" ]; then
    echo "py_open3d: TP_REQUIRE_DATASETS=1: a missing peer is a failure" >&2
    exit 1
  fi
  echo "py_open3d: skipping (the benchmark reports the Open3D peer as absent)" >&2
  exit 77
}

if [ -f "$stamp" ] && [ -x "$venv/bin/python" ]; then
  echo "py_open3d: $venv ready ($(cat "$stamp"))"
  exit 0
fi
mkdir -p "$build" || missing "cannot create $build"
"$py" -m venv "$venv" > "$build/pyenv_open3d_setup.log" 2>&1 ||
  missing "'$py -m venv $venv' failed (install python3-venv): $(tail -2 "$build/pyenv_open3d_setup.log")"
installed=""
if "$venv/bin/pip" install --disable-pip-version-check --timeout 60 --retries 1 "${pins[@]}" \
  >> "$build/pyenv_open3d_setup.log" 2>&1; then
  installed="${pins[*]}"
elif "$venv/bin/pip" install --disable-pip-version-check --timeout 60 --retries 1 "${fallback[@]}" \
  >> "$build/pyenv_open3d_setup.log" 2>&1; then
  installed="${fallback[*]}"
else
  missing "pip could not install ${pins[*]} nor ${fallback[*]}: $(tail -2 "$build/pyenv_open3d_setup.log")"
fi
"$venv/bin/python" -c "import open3d, numpy" >> "$build/pyenv_open3d_setup.log" 2>&1 ||
  missing "installed Open3D does not import: $(tail -2 "$build/pyenv_open3d_setup.log")"
echo "$installed" > "$stamp"
echo "py_open3d: $venv ready ($installed)"
