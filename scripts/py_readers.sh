#!/usr/bin/env bash
# Developer-side independent readers for the ROS 2 wire-layout tests (issue 18): a Python venv under
# the build folder with rosbags (ROS 2 message definitions, an independent CDR (de)serialiser,
# rosbag2 readers) and mcap + mcap-ros2-support (MCAP readers), at pinned versions; websockets (the
# Foxglove live-view test's client, transport/foxglove/).
#
# Usage: scripts/py_readers.sh BUILD_DIR        -> BUILD_DIR/pyenv/bin/python
# Idempotent: a venv that already has the pinned versions is kept (no network needed then).
# Exit codes: 0 ready; 77 pip could not install (no network, no venv module), unless
# TP_REQUIRE_DATASETS=1, then 1 (CI must not pass by testing nothing).
set -u
build=${1:?usage: py_readers.sh BUILD_DIR}
venv="$build/pyenv"
stamp="$venv/.tp_readers_ok"
pins=(rosbags==0.11.9 mcap==1.6.0 mcap-ros2-support==0.6.0 websockets==15.0.1)
py=${TP_PYTHON:-/usr/bin/python3}  # Debian's (python3-venv, scripts/install_deps.sh)
[ -x "$py" ] || py=python3

missing() {
  echo "py_readers: $*" >&2
  if [ "${TP_REQUIRE_DATASETS:-}" = "1" ]; then
    echo "py_readers: TP_REQUIRE_DATASETS=1: a missing independent reader is a failure" >&2
    exit 1
  fi
  echo "py_readers: skipping (the ROS 2 interop tests will report themselves skipped)" >&2
  exit 77
}

if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "${pins[*]}" ] && [ -x "$venv/bin/python" ]; then
  echo "py_readers: $venv ready (${pins[*]})"
  exit 0
fi
mkdir -p "$build" || missing "cannot create $build"
"$py" -m venv "$venv" > "$build/pyenv_setup.log" 2>&1 ||
  missing "'$py -m venv $venv' failed (install python3-venv): $(tail -2 "$build/pyenv_setup.log")"
"$venv/bin/pip" install --disable-pip-version-check --timeout 30 --retries 1 "${pins[@]}" \
  >> "$build/pyenv_setup.log" 2>&1 ||
  missing "pip could not install ${pins[*]} (no network?): $(tail -2 "$build/pyenv_setup.log")"
"$venv/bin/python" -c "import rosbags, mcap, mcap_ros2, websockets" \
  >> "$build/pyenv_setup.log" 2>&1 ||
  missing "installed readers do not import: $(tail -2 "$build/pyenv_setup.log")"
echo "${pins[*]}" > "$stamp"
echo "py_readers: $venv ready (${pins[*]})"
