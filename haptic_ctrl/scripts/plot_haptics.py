#!/usr/bin/env python3
"""Plots for tp_eval_haptics: fig9.png (tip forces during docking, phases marked, as the paper's Fig 9),
transparency.png (user force along the free-space loop per compensation) and stability.png (contact
depth under a pure push at K = 1..16 x K_H). Usage: plot_haptics.py OUT_DIR"""
import csv
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def main(out):
    rows = read(f"{out}/fig9.csv")
    t = [float(r["t"]) for r in rows]
    fig, ax = plt.subplots(figsize=(10, 4.5))
    for key, label in (("fx_task", "Fx (front/back, insertion)"), ("fy_task", "Fy (left/right)"),
                       ("fz_task", "Fz (top/bottom)")):
        ax.plot(t, [float(r[key]) for r in rows], lw=0.8, label=label)
    phases = {r["name"]: float(r["t"]) for r in read(f"{out}/fig9_phases.csv")}
    names = {"t1_touch_front": "t1 touch front", "t2_inside": "t2 inside", "t3_touch_back": "t3 touch back"}
    for k, v in phases.items():
        if v >= 0:
            ax.axvline(v, color="k", ls="--", lw=0.8)
            ax.text(v, ax.get_ylim()[1] * 0.92, " " + names.get(k, k), fontsize=8)
    ax.set_xlabel("time (s)")
    # Scripted hand-path segments (grey, bottom) besides the contact events (black, top).
    prev = None
    for r in rows:
        if r["phase"] != prev:
            ax.axvline(float(r["t"]), color="0.6", ls=":", lw=0.8)
            ax.text(float(r["t"]), ax.get_ylim()[0] + 0.05, " " + r["phase"], fontsize=7, color="0.4", rotation=90,
                    va="bottom")
            prev = r["phase"]
    ax.set_ylabel("hand force on the tip (force sensor), task frame (N)")
    ax.set_title("Forces during the docking procedure (cf. paper Fig 9; simulated WAM, force sensor)")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(f"{out}/fig9.png", dpi=120)

    tr = defaultdict(lambda: ([], []))
    for r in read(f"{out}/transparency.csv"):
        tr[r["condition"]][0].append(float(r["t"]))
        tr[r["condition"]][1].append(float(r["norm"]))
    fig, ax = plt.subplots(figsize=(9, 4))
    for k, (tt, ff) in tr.items():
        ax.plot(tt, ff, lw=0.9, label=k)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("|user force| (N)")
    ax.set_yscale("log")
    ax.set_title("Free-space transparency: force to move the arm along the loop")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(f"{out}/transparency.png", dpi=120)

    st = defaultdict(lambda: ([], []))
    for r in read(f"{out}/stability.csv"):
        st[float(r["k"])][0].append(float(r["t"]))
        st[float(r["k"])][1].append(1000 * float(r["depth"]))
    fig, ax = plt.subplots(figsize=(9, 4))
    for k in sorted(st):
        ax.plot(*st[k], lw=0.8, label=f"K = {k:.0f} N/m")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("penetration depth (mm)")
    ax.set_title("Pure 6 N push into the front face, 1 kHz: stability vs stiffness")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(f"{out}/stability.png", dpi=120)


if __name__ == "__main__":
    main(sys.argv[1])
