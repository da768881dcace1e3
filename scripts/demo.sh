#!/usr/bin/env bash
# The main job (make demo): the whole tele-presence session on one machine, on loopback DDS.
#   1. renders the synthetic datasets (remote docking site, seven cameras; head camera; cube), and
#      the site's head-camera session (local_station --write-head-scene: the arm's simulated docking
#      cycle as the end effector's keyframes, 60 frames/s), unless they are there already
#      (DEMO_RERENDER=1 renders again);
#   2. starts the remote acquisition cluster: one tp_acquire per triple (t0, t1, t2), replaying the
#      docking dataset at its frame rate, looping, publishing over DDS;
#   3. starts two local stations on the same remote model: `station` (vision loop on the head camera,
#      HMD overlay video and snapshots, haptic loop with the simulated user docking) and `station2`
#      (a second user at another site, docking_site_b.yaml: haptics only; they hold a laptop in
#      front of the slot until the first user's laptop has come down onto it, then move it away:
#      each feels the other's laptop, issue 19);
#   4. mid-docking, kills the t2 node and restarts it 6 s later (the stations keep the last model,
#      say so, and reconnect);
#   5. after about a minute, stops everything, runs the pose evaluation (Table 1, Fig 8; shortened;
#      DEMO_SKIP_POSE_EVAL=1 keeps the last one, for repeated runs of the session),
#      and writes out/demo/report.html with its figures in out/demo/metrics.json.
# Usage: scripts/demo.sh BUILD_DIR OUT_DIR
set -euo pipefail
build=${1:-build}
out=${2:-out/demo}
session_s=${DEMO_SESSION_S:-50}
domain=${DEMO_DOMAIN:-42}
# Frame sets queued per triple at the nodes before the oldest is dropped (tp_acquire --queue).
node_queue=${DEMO_NODE_QUEUE:-2}
partition=demo_$$
py=/usr/bin/python3
[ -x "$py" ] || py=python3
mkdir -p "$out"
sess="$out/session"
rm -rf "$sess"
mkdir -p "$sess"

if [ "${DEMO_RERENDER:-0}" = 1 ] || [ ! -f "$out/docking_remote/dataset.yaml" ] || [ ! -f "$out/headcam_docking/dataset.yaml" ]; then
  echo "[demo] rendering the synthetic datasets into $out (1-2 minutes on 2 cores)"
  "$build/bin/tp_synth" --out "$out" --overwrite
else
  echo "[demo] datasets already in $out (DEMO_RERENDER=1 renders them again)"
fi
site=local_station/config/docking_site.yaml
if [ "${DEMO_RERENDER:-0}" = 1 ] || [ ! -f "$out/headcam_session/dataset.yaml" ]; then
  echo "[demo] rendering the head-camera session of $site (one docking cycle at 60 frames/s; 2-5 minutes on 2 cores)"
  "$build/bin/local_station" --site "$site" --write-head-scene "$out/headcam_session.yaml"
  "$build/bin/tp_synth" --out "$out" --overwrite "$out/headcam_session.yaml"
fi

pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT

start_node() {  # triple, log suffix
  "$build/bin/tp_acquire" --dataset "$out/docking_remote" --triples "$1" --publish --realtime --loop --queue "$node_queue" \
    --domain "$domain" --partition "$partition" --quiet --stats-json "$sess/node_$1$2.json" \
    >"$sess/node_$1$2.log" 2>&1 &
  echo $!
}

echo "[demo] recording the session to $out/session.mcap (tp_record, domain $domain, partition $partition)"
"$build/bin/tp_record" --domain "$domain" --partition "$partition" --out "$out/session.mcap" \
  --stats-json "$sess/record.json" 2>"$sess/record.log" &
rec=$!
pids+=("$rec")
sleep 1  # discovery of the recorder's participant before the nodes start writing

echo "[demo] remote cluster: tp_acquire x 3 (t0 t1 t2), domain $domain, partition $partition"
declare -A node
for t in t0 t1 t2; do
  node[$t]=$(start_node $t "")
  pids+=("${node[$t]}")
done

site_b=local_station/config/docking_site_b.yaml
# DEMO_USER_STATE_DELAY_MS=50: both stations hold every received user state that long before use
# (a one-way delay between the users; this kernel has no netem).
delay_flag=(--user-state-delay-ms "${DEMO_USER_STATE_DELAY_MS:-0}")
echo "[demo] local stations: 'station' (vision + overlay + haptics; docks) and 'station2' (haptics; blocks the slot for a while), ${session_s} s"
# DEMO_FOXGLOVE_PORT=8765: the first station also serves its live view (Foxglove: Open connection ->
# Foxglove WebSocket -> ws://localhost:8765) while the session runs.
"$build/bin/local_station" --site "$site" --name station --domain "$domain" --partition "$partition" --min-backgrounds 3 \
  "${delay_flag[@]}" --head "$out/headcam_session" --out "$sess" --duration "$session_s" --report "$sess/station.json" \
  ${DEMO_FOXGLOVE_PORT:+--foxglove "$DEMO_FOXGLOVE_PORT"} 2>"$sess/station.log" &
st1=$!
pids+=("$st1")
"$build/bin/local_station" --site "$site_b" --name station2 --domain "$domain" --partition "$partition" --min-backgrounds 3 \
  "${delay_flag[@]}" --head none --out "$sess" --duration "$session_s" --report "$sess/station2.json" 2>"$sess/station2.log" &
st2=$!
pids+=("$st2")

# Wait until the first station's haptics run (its first model holds the three backgrounds).
for _ in $(seq 1 600); do
  grep -q "background of t2" "$sess/station.log" 2>/dev/null && grep -q " 1 s:" "$sess/station.log" 2>/dev/null && break
  sleep 0.2
done
echo "[demo] docking started; in 6 s node t2 is killed, 6 s later restarted"
sleep 6
kill "${node[t2]}" 2>/dev/null || true
wait "${node[t2]}" 2>/dev/null || true
echo "[demo] node t2 killed"
sleep 6
node[t2]=$(start_node t2 "_restarted")
pids+=("${node[t2]}")
echo "[demo] node t2 restarted"
# The remote site's view of the local users (issue 19): the laptops and heads the stations publish
# on tp_user_state, drawn into a recorded frame of a remote camera.
"$build/bin/tp_remote_view" --dataset "$out/docking_remote" --frame 0 --camera cam2 --duration 3 \
  --domain "$domain" --partition "$partition" --min-stations 2 --quiet --out "$sess/remote_view.png" \
  >"$sess/remote_view.log" 2>&1 ||
  echo "[demo] tp_remote_view saw fewer than 2 users (see $sess/remote_view.log)"
echo "[demo] the remote site's view of the local users: $sess/remote_view.png"

rc1=0
rc2=0
wait "$st1" || rc1=$?
wait "$st2" || rc2=$?
for t in t0 t1 t2; do kill -INT "${node[$t]}" 2>/dev/null || true; done
sleep 1
kill -INT "$rec" 2>/dev/null || true
rec_rc=0
wait "$rec" || rec_rc=$?
[ "$rec_rc" = 0 ] || echo "[demo] tp_record exited with $rec_rc (see $sess/record.log)"
"$build/bin/tp_record" --info "$out/session.mcap" >"$out/session_info.json" 2>>"$sess/record.log" ||
  echo "[demo] tp_record --info failed (see $sess/record.log)"
cleanup
trap - EXIT
echo "[demo] stations exited with $rc1 and $rc2"
tail -n 3 "$sess/station.log" "$sess/station2.log" | sed 's/^/  /'

if [ "${DEMO_SKIP_POSE_EVAL:-0}" = 1 ] && [ -f "$out/eval_pose/table1.csv" ]; then
  echo "[demo] pose evaluation skipped (DEMO_SKIP_POSE_EVAL=1; the report uses $out/eval_pose as it is)"
else
  echo "[demo] pose evaluation (Table 1, Fig 8; shortened: 200 frames per distance, 400 cube frames)"
  "$build/bin/tp_eval_pose" --out "$out/eval_pose" --only table1,fig8 --frames 200 --fig8-frames 400 --quiet \
    >"$out/eval_pose.log" 2>&1 || echo "[demo] tp_eval_pose failed (see $out/eval_pose.log)"
fi

"$py" scripts/make_report.py "$out"
echo "[demo] report: $out/report.html (figures in $out/metrics.json)"
[ "$rc1" = 0 ] && [ "$rc2" = 0 ]
