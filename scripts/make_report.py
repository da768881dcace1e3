#!/usr/bin/env python3
"""Writes OUT/report.html and OUT/metrics.json from a `make demo` session (scripts/demo.sh).

Reads OUT/session/ (station*.json reports, station*_haptics.csv traces, node_*.json acquisition
reports, overlay snapshots) and OUT/eval_pose/ (tp_eval_pose: table1.csv, fig8.csv, fig8.png).
Figures: the HMD overlay snapshots, the tip forces during the live docking (as the paper's Fig 9),
the tracking table (Table 1), the pose accuracy plot (Fig 8), the latency histogram (model age,
transport latency, remote capture to emit) and the timing table of every stage.

Usage: make_report.py OUT_DIR"""
import csv
import glob
import html
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def read_csv(path):
    try:
        with open(path) as f:
            return list(csv.DictReader(f))
    except OSError:
        return []


def pct(v, q):
    if not v:
        return None
    s = sorted(v)
    return s[min(len(s) - 1, int(q * (len(s) - 1) + 0.5))]


def fig9(trace, phases, path, title):
    t = [float(r["t"]) for r in trace]
    fig, ax = plt.subplots(figsize=(10, 4.2))
    # Robot frame: x = insertion (station +y), y = station -x, z = up.
    for key, label in (("fx", "Fx robot (insertion, front/back)"), ("fy", "Fy robot (left/right)"),
                       ("fz", "Fz robot (top/bottom)")):
        ax.plot(t, [float(r[key]) for r in trace], lw=0.8, label=label)
    for ph in phases:
        ax.axvline(ph["end_s"], color="0.6", ls=":", lw=0.8)
        ax.text(ph["end_s"], ax.get_ylim()[0], " end " + ph["name"], fontsize=7, color="0.35", rotation=90,
                va="bottom")
    ax.set_xlabel("time (s, simulated arm)")
    ax.set_ylabel("force on the user (N)")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def latency_hist(series, path):
    fig, ax = plt.subplots(figsize=(8, 3.8))
    for label, v in series:
        if v:
            ax.hist(v, bins=30, alpha=0.55, label=f"{label} (n={len(v)}, p95 {pct(v, 0.95):.0f} ms)")
    ax.set_xlabel("ms")
    ax.set_ylabel("count")
    ax.set_title("Model age: received region to collision model in use (station), and its parts")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(rows, header):
    h = "<table><tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in header) + "</tr>"
    for r in rows:
        h += "<tr>" + "".join(f"<td>{html.escape(fmt(c))}</td>" for c in r) + "</tr>"
    return h + "</table>"


def fmt(x):
    if isinstance(x, float):
        return f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}"
    return "" if x is None else str(x)


def recording_section(out, metrics, body):
    """The session recording (tp_record, issue 18): file size and message counts per topic."""
    path = os.path.join(out, "session.mcap")
    info = load_json(os.path.join(out, "session_info.json"))
    if not os.path.exists(path) or not info:
        body.append("<h2>Recording</h2><p>No session.mcap (tp_record did not run).</p>")
        return
    rec = load_json(os.path.join(out, "session", "record.json")) or {}
    topics = info.get("topics", {})
    metrics["recording"] = {
        "file": "session.mcap", "bytes": os.path.getsize(path), "messages": info.get("messages"),
        "chunks": info.get("chunks"), "source": info.get("source"),
        "duration_s": info.get("duration_s"),
        "topics": {t: v.get("messages") for t, v in topics.items()},
        "recorder_mb_per_s": rec.get("mb_per_s"),
        "recorder_cpu_fraction_of_one_core": rec.get("cpu_fraction_of_one_core"),
        "recorder_cpu_percent_per_10mbps": rec.get("cpu_percent_per_10mbps"),
        "recorder_dds_lost": rec.get("dds_lost"),
    }
    rows = [(t, v.get("schema", ""), v.get("schema_encoding", ""), v.get("messages"))
            for t, v in sorted(topics.items())]  # table() escapes
    mb = os.path.getsize(path) / 1e6
    note = "" if info.get("source") == "summary" else (
        " <b>The file has no summary</b> (" + html.escape(str(info.get("summary_missing"))) +
        "); repair it with <code>tp_record --repair</code>.")
    duration = "" if info.get("duration_s") is None else f", {info['duration_s']:.1f} s"
    body.append(
        "<h2>Recording</h2><p><a href='session.mcap'>session.mcap</a>: "
        f"{mb:.1f} MB, {info.get('messages')} messages in {info.get('chunks')} chunks{duration}; "
        f"recorder: {fmt(rec.get('mb_per_s'))} MB/s, CPU "
        f"{fmt(100 * rec['cpu_fraction_of_one_core'] if 'cpu_fraction_of_one_core' in rec else None)}"
        f" % of one core ({fmt(rec.get('cpu_percent_per_10mbps'))} % per 10 MB/s), "
        f"DDS losses {fmt(rec.get('dds_lost'))}. Opens in Foxglove; "
        f"<code>rosbags.rosbag2.Reader</code> reads it as rosbag2 MCAP.{note}</p>"
        + table(rows, ["topic", "schema", "encoding", "messages"]))


def user_force_plot(stations, sess, path):
    """Per station: the force its user felt from the other user's object (its trace), and, paired at the
    other station's measured times, what the other user felt from this one and their mismatch."""
    names = [n for n, r in stations.items() if (r.get("user_contact") or {}).get("episodes")]
    if not names:
        return False
    fig, axes = plt.subplots(len(names), 1, figsize=(10, 2.6 * len(names) + 0.6), squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        trace = read_csv(os.path.join(sess, f"{name}_haptics.csv"))
        if trace and "f_user" in trace[0]:
            ax.plot([float(r["wall_t"]) for r in trace], [float(r["f_user"]) for r in trace], lw=0.9,
                    label=f"{name}: |F| from the other user's laptop (its 1 kHz trace)")
        pairs = (stations[name].get("user_contact") or {}).get("pairs") or {}
        if pairs.get("t"):
            ts = pairs["t"]  # s since the haptic loop started, as the trace's wall_t
            ax.plot(ts, pairs["theirs_n"], ".", ms=2.5, label="|F| the other user felt from this laptop (its state)")
            ax.plot(ts, pairs["mismatch_n"], ".", ms=2.5, label="mismatch |F_mine + F_theirs|")
        ax.set_ylabel("N")
        ax.legend(fontsize=7, loc="upper right")
        ax.set_title(f"{name}: contact between the users' laptops", fontsize=9)
    axes[-1, 0].set_xlabel("time since the haptic loop started (s, wall clock)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def collaboration_section(out, metrics, stations=None):
    """The users' states between the stations, their contact, and the remote site's view of them (issue 19)."""
    rows, touch = [], []
    for name, s in metrics["stations"].items():
        lat = s.get("user_state_latency_ms")
        if lat is None:
            continue
        rec = s.get("user_states_received") or {}
        rows.append([name, s.get("user_states_published"), ", ".join(f"{k}: {v}" for k, v in rec.items()) or "none",
                     fmt(lat.get("p50")), fmt(lat.get("p95")), fmt(lat.get("max")), s.get("user_states_rejected"),
                     s.get("other_users_drawn_frames")])
        uc = s.get("user_contact")
        if uc:
            mm, st, rel = (uc.get(k) or {} for k in
                           ("force_mismatch_n", "force_mismatch_steady_n", "force_mismatch_steady_relative"))
            touch.append([name, uc.get("episodes"), fmt(uc.get("contact_s")), fmt(uc.get("max_force_n")),
                          uc.get("force_pairs"), fmt(mm.get("p50")), fmt(mm.get("p95")), fmt(st.get("p50")),
                          fmt(st.get("p95")), fmt(rel.get("p50"))])
    if not rows:
        return []
    body = ["<h2>Collaboration: the users' states</h2>" + table(
        rows, ["station", "states published", "states received (per station)", "publish to take p50 (ms)",
               "p95 (ms)", "max (ms)", "rejected", "overlay frames drawing another user"]) +
        "<p>Each station publishes its user's head, held laptop, contact force (and, per other user, the force "
        "from that user's laptop) and status on <code>tp_user_state</code> (100 Hz, best effort, 0.5 s "
        "liveliness) in the shared world frame, each through its own site's placement; each other station "
        "takes them, draws the other users' laptops in its overlay and feels them as moving obstacles "
        "(<code>haptic_ctrl/moving_obstacles.h</code>). The shared task: <code>station</code> docks "
        "(<code>docking_site.yaml</code>); <code>station2</code>'s user (<code>docking_site_b.yaml</code>, "
        "placed differently) holds a laptop in front of the slot, so the first laptop comes down onto it, "
        "then moves it away.</p>"]
    if touch:
        body.append("<h3>Contact between the users</h3>" + table(
            touch, ["station", "contacts", "in contact (s)", "max |F| (N)", "force pairs",
                    "mismatch p50 (N)", "p95 (N)", "steady p50 (N)", "steady p95 (N)", "steady relative p50"]) +
            "<p>Mismatch: |F_mine + F_theirs| (0 for equal and opposite), where F_mine is the force this user's "
            "laptop felt from the other's and F_theirs the one the other station says its laptop felt from this "
            "one, at the other station's measured time (this side interpolated between its own published states). "
            "All pairs with either above 0.5 N; steady: both above 0.5 N (the delay's onset and release left out).</p>")
    sess = os.path.join(out, "session")
    if stations and user_force_plot(stations, sess, os.path.join(out, "user_contact.png")):
        body.append("<img src='user_contact.png' width='900'>")
    view = load_json(os.path.join(sess, "remote_view.json"))
    if os.path.exists(os.path.join(sess, "remote_view.png")):
        n = len(view.get("stations", [])) if isinstance(view, dict) else 0
        body.append(f"<h3>The remote site's view of the local users (<code>tp_remote_view</code>, {n} users)</h3>"
                    "<img src='session/remote_view.png' width='640'>")
    return body


def main(out):
    sess = os.path.join(out, "session")
    stations = {}
    for p in sorted(glob.glob(os.path.join(sess, "station*.json"))):
        r = load_json(p)
        if r:
            stations[r["name"]] = r
    nodes = {}
    for p in sorted(glob.glob(os.path.join(sess, "node_*.json"))):
        r = load_json(p)
        if r:
            nodes[os.path.basename(p)[5:-5]] = r
    metrics = {"stations": {}, "nodes": {}, "eval_pose": {}}
    body = []
    figs = []

    # ---- stations
    ages, wires, node_lat = [], [], []
    for name, r in stations.items():
        m, h, v, o = r["model"], r["haptics"], r["vision"], r["overlay"]
        ages += m.get("age_ms_samples", [])
        metrics["stations"][name] = {
            "model_age_ms": m["age_ms"], "station_age_ms": m["station_age_ms"], "wire_latency_ms": m["wire_latency_ms"],
            "capture_to_in_use_ms": m.get("capture_to_in_use_ms"), "capture_to_take_ms": m.get("capture_to_take_ms"),
            "receive_to_in_use_ms": m.get("receive_to_in_use_ms"),
            "seen_felt_gap_frames": r.get("seen_felt_gap_frames"), "seen_felt": r.get("seen_felt"),
            "docking_outcome": h.get("docking_outcome"), "docked_cycles": h.get("docked_cycles"),
            "cycles": h.get("cycles"), "user": h.get("user"), "haptic_fault_t": h.get("fault_t"),
            "overlay_stale_frames": o.get("stale_frames"), "vision_dropped": v.get("dropped"),
            "model_build_ms": m["build_ms"], "models_built": m["built"], "models_swapped_in": m.get("swapped_in"),
            "model_triangles": m["triangles"], "model_voxels": m.get("voxels"),
            "haptic_ticks": h["ticks"], "haptic_overruns": h["overruns"], "haptic_realtime_priority": h.get("realtime_priority"),
            "haptic_compute_mean_us": h["compute_mean_us"], "haptic_compute_max_us": h["compute_max_us"],
            "haptic_period_max_us": h["period_max_us"], "faults": h["faults"],
            "phases": [{k: p.get(k) for k in ("name", "max_force_n", "contact_ticks")} for p in h["phases"]],
            "final_laptop_in_station": h.get("final_laptop_in_station"),
            "vision_hz": v["hz"], "vision_frames": v["frames"], "vision_skipped": v["skipped"],
            "vision_tracked": v["tracked"], "vision_ms_mean": v["ms_mean"], "vision_ms_p95": v["ms_p95"],
            "prediction": v["prediction"], "overlay_hz": o["hz"], "overlay_ms_mean": o["ms_mean"],
            "overlay_frames": o["frames"], "events": r["scene"]["events"],
            "regions_received": r["scene"]["regions_received"], "rejected": r["scene"]["model_rejected"] + r["scene"]["transport_rejected"],
        }
        us = r.get("user_state")
        if us:  # collaboration (issue 19): this user's state out, the other users' in
            metrics["stations"][name].update({
                "user_state_latency_ms": us.get("latency_ms"), "user_states_published": us.get("published"),
                "user_states_received": us.get("received"), "user_states_rejected": us.get("rejected"),
                "user_events": us.get("events"),
                "other_users_drawn_frames": o.get("other_users_drawn_frames"),
            })
        uc = r.get("user_contact")
        if uc:  # touch between the users (issue 19): contacts with the other user's object, mismatch
            metrics["stations"][name]["user_contact"] = {k: v for k, v in uc.items() if k != "pairs"}
        trace = read_csv(os.path.join(sess, f"{name}_haptics.csv"))
        if trace:
            png = f"fig9_{name}.png"
            fig9(trace, h["phases"], os.path.join(out, png), f"{name}: forces at the tip during docking on the received model")
            figs.append((png, f"Fig 9 ({name}): forces felt while docking against the collision model built from the "
                              f"received points; faults: {h['faults']}"))
    for name, r in nodes.items():
        lat = [t["ms"].get("latency", {}).get("mean") for t in r.get("triples", [])]
        node_lat += [x for x in lat if x is not None]
        metrics["nodes"][name] = {
            "rig_frames_per_s": r.get("rig_frames_per_s"), "wall_s": r.get("wall_s"),
            "triples": {t["name"]: {k: t["ms"][k] for k in t["ms"]} | {"processed": t["processed"], "dropped": t["dropped"]}
                        for t in r.get("triples", [])}}
    for r in stations.values():
        wires += [r["model"]["wire_latency_ms"]["p50"]] if r["model"]["wire_latency_ms"]["n"] else []
    if ages:
        latency_hist([("model age at the station", ages)], os.path.join(out, "latency.png"))
        figs.insert(0, ("latency.png", "Latency histogram: age of the collision model in use (newest region's DDS "
                                        "transport latency + station receive-to-in-use), per swapped-in model"))

    # ---- overlay snapshots
    snaps = []
    for r in stations.values():
        snaps += [os.path.join("session", s) for s in r["overlay"].get("snapshots", [])]

    # ---- pose evaluation
    ep = os.path.join(out, "eval_pose")
    t1 = read_csv(os.path.join(ep, "table1.csv"))
    f8 = read_csv(os.path.join(ep, "fig8.csv"))
    metrics["eval_pose"]["table1"] = t1
    metrics["eval_pose"]["fig8"] = f8

    # ---- timing table of every stage
    timing = []
    for name, r in nodes.items():
        for t in r.get("triples", []):
            for stage in ("rectify", "change", "stereo", "points", "total", "latency"):
                s = t["ms"].get(stage)
                if s:
                    timing.append([f"remote {name} ({t['name']})", stage + (" (capture to emit)" if stage == "latency" else ""),
                                   s.get("p50"), s.get("p95"), s.get("n")])
    for name, r in stations.items():
        m, h, v, o = r["model"], r["haptics"], r["vision"], r["overlay"]
        timing.append([name, "transport (DDS source timestamp to take)", m["wire_latency_ms"]["p50"], m["wire_latency_ms"]["p95"], m["wire_latency_ms"]["n"]])
        timing.append([name, "collision model build (voxels, merged mesh, FCL BVH)", m["build_ms"]["p50"], m["build_ms"]["p95"], m["build_ms"]["n"]])
        timing.append([name, "model age: received region to model in use", m["station_age_ms"]["p50"], m["station_age_ms"]["p95"], m["station_age_ms"]["n"]])
        timing.append([name, f"haptic tick compute (mean / max, us; {h['overruns']} overruns in {h['ticks']})",
                       h["compute_mean_us"] / 1e3, h["compute_max_us"] / 1e3, h["ticks"]])
        if v["frames"]:
            timing.append([name, f"vision: tracking + pose ({v['hz']:.1f} Hz at the camera's rate)", pct(v.get("ms_samples", []), 0.5), v["ms_p95"], v["frames"]])
        if o["frames"]:
            timing.append([name, f"overlay render ({o['hz']:.2f} Hz)", o["ms_mean"], None, o["frames"]])
    metrics["timing_ms"] = [{"where": a, "stage": b, "p50": c, "p95": d, "n": e} for a, b, c, d, e in timing]

    # ---- model freshness summary
    st_age = [r["model"]["station_age_ms"]["p95"] for r in stations.values() if r["model"]["station_age_ms"]["n"]]
    metrics["model_freshness"] = {
        "station_p95_ms": max(st_age) if st_age else None,
        "remote_capture_to_emit_mean_ms": (sum(node_lat) / len(node_lat)) if node_lat else None,
        "note": "model age = remote capture-to-emit (node report) + DDS transport + station receive-to-in-use; "
                "the station part and transport are measured per model, the remote part per frame by the node",
    }

    recording_body = []  # the session recording (issue 18), placed before the timing table
    recording_section(out, metrics, recording_body)
    with open(os.path.join(out, "metrics.json"), "w") as f:
        json.dump(metrics, f, indent=1)

    # ---- HTML
    body.append("<h1>Tele-presence session (make demo)</h1>")
    body.append("<p>Remote cluster: one <code>tp_acquire</code> per triple replaying the synthetic docking dataset at "
                "10 fps over Cyclone DDS on loopback; two <code>local_station</code> processes on the same remote model. "
                "Numbers in <a href='metrics.json'>metrics.json</a>.</p>")
    rows = []
    for name, s in metrics["stations"].items():
        rows.append([name, s["models_built"], s["model_age_ms"]["p50"], s["model_age_ms"]["p95"], s["haptic_ticks"],
                     s["haptic_overruns"], s["faults"], s["vision_hz"], s["overlay_hz"], s["rejected"]])
    body.append("<h2>Summary</h2>" + table(rows, ["station", "models built", "model age p50 (ms)", "p95 (ms)",
                                                   "haptic ticks", "overruns", "faults", "vision Hz", "overlay Hz",
                                                   "bad samples rejected"]))
    fr = metrics["model_freshness"]
    body.append(f"<p>Remote capture to emit (node report, mean over triples): {fmt(fr['remote_capture_to_emit_mean_ms'])} ms; "
                f"station part p95: {fmt(fr['station_p95_ms'])} ms. {html.escape(fr['note'])}.</p>")
    for name, s in metrics["stations"].items():
        body.append(f"<h3>{html.escape(name)}: docking phases</h3>" + table(
            [[p["name"], p["max_force_n"], p["contact_ticks"]] for p in s["phases"]],
            ["phase", "max |F| (N)", "ticks with |F| > 0.5 N"]))
        body.append("<p>Events: " + "; ".join(html.escape(e) for e in s["events"]) + "</p>")
        if s.get("cycles"):
            body.append(f"<p>Docking: <b>{html.escape(str(s.get('docking_outcome')))}</b></p>" + table(
                [[c["cycle"], c["outcome"]] for c in s["cycles"]], ["cycle", "outcome"]))
            u = s.get("user") or {}
            if u.get("waits_for_tool"):
                body.append(f"<p>The user waits for the laptop (the hand's path stops while it is held): "
                            f"{u.get('stalls')} stall(s), {fmt(u.get('stalled_s'))} s in all, longest "
                            f"{fmt(u.get('longest_stall_s'))} s; gave up: {u.get('gave_up')}.</p>")
        parts = [("capture (node wall-clock stamp) to take", s.get("capture_to_take_ms")),
                 ("receive to model in use", s.get("receive_to_in_use_ms")),
                 ("capture to model in use", s.get("capture_to_in_use_ms"))]
        if any(p and p.get("n") for _, p in parts):
            body.append(f"<h3>{html.escape(name)}: model age in its parts</h3>" + table(
                [[lab, p.get("p50"), p.get("p95"), p.get("max"), p.get("n")] for lab, p in parts if p],
                ["part", "p50 (ms)", "p95 (ms)", "max (ms)", "models"]))
        sf = s.get("seen_felt") or []
        if sf:
            trace = read_csv(os.path.join(sess, f"{name}_haptics.csv"))
            def force_at(t):
                if t is None or not trace:
                    return None
                for row in trace:
                    if float(row["t"]) >= t:
                        return float(row["f"])
                return None
            body.append(f"<h3>{html.escape(name)}: seen and felt</h3>" + table(
                [[c["cycle"], c.get("felt_t"), fmt(force_at(c.get("felt_t"))), c.get("seen_t"), c.get("gap_frames"),
                  c.get("drawn_t"), c.get("drawn_gap_frames")] for c in sf],
                ["cycle", "first contact force (s)", "|F| then (N)", "first head frame showing contact (s)",
                 "gap (head frames)", "first overlay frame drawn with contact (s)", "gap (head frames)"]) +
                "<p>Times on the user's path clock. Seen: the laptop as the overlay draws it (the arm's pose at the "
                "frame) against the model it draws, at every head-camera frame; drawn: the overlay frames actually "
                "rendered (fewer when the overlay runs slower than the camera).</p>")
            snap = stations[name]["overlay"].get("contact_snapshot")
            if snap:
                body.append(f"<p>The frame seen at the first contact (cycle 1):</p><img src='session/{html.escape(snap)}' width='900'>")
        pr = s["prediction"]
        if pr["stale_mm"]["n"]:
            body.append(f"<p>Vision: {s['vision_frames']} frames, {s['vision_skipped']} skipped, {s['vision_tracked']} tracked. "
                        f"One-frame latency hidden by constant-velocity prediction of cam_from_fiducials: error vs the next frame's "
                        f"truth, median {pr['stale_mm']['p50']:.2f} mm / {pr['stale_deg']['p50']:.2f} deg without, "
                        f"{pr['predicted_mm']['p50']:.2f} mm / {pr['predicted_deg']['p50']:.2f} deg with prediction.</p>")
    if snaps:
        body.append("<h2>HMD overlay (side-by-side stereo)</h2>" + "".join(
            f"<img src='{html.escape(s)}' width='900'><br>" for s in snaps[:4]))
    for png, cap in figs:
        body.append(f"<h2>{html.escape(cap.split(':')[0])}</h2><img src='{png}' width='900'><p>{html.escape(cap)}</p>")
    if t1:
        body.append("<h2>Table 1: tracking</h2>" + table(
            [[r["distance_in"], r["occluding_hand"], r["frames"], r["percent_tracked"], r["acquired"], r["rot_err_deg_median"],
              r["trans_err_mm_median"]] for r in t1],
            ["distance (in)", "occluding hand", "frames", "% tracked", "acquisitions", "rotation error median (deg)",
             "translation error median (mm)"]))
    if os.path.exists(os.path.join(ep, "fig8.png")):
        body.append("<h2>Fig 8: pose accuracy</h2><img src='eval_pose/fig8.png' width='800'>")
    body.extend(collaboration_section(out, metrics, stations))
    body.extend(recording_body)
    body.append("<h2>Timing of every stage</h2>" + table(timing, ["where", "stage", "p50 (ms)", "p95 (ms)", "n"]))
    page = ("<!doctype html><html><head><meta charset='utf-8'><title>tele-presence demo</title><style>"
            "body{font-family:sans-serif;max-width:1000px;margin:auto} table{border-collapse:collapse;margin:8px 0}"
            "td,th{border:1px solid #bbb;padding:3px 7px;font-size:13px}</style></head><body>"
            + "\n".join(body) + "</body></html>")
    with open(os.path.join(out, "report.html"), "w") as f:
        f.write(page)


if __name__ == "__main__":
    if len(sys.argv) != 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0 if len(sys.argv) == 2 else 2)
    main(sys.argv[1])
