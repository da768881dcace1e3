#!/usr/bin/python3
"""Plots for tp_eval_pose: reads the CSV files in DIR and writes PNGs beside them.

Usage: /usr/bin/python3 plot_eval_pose.py DIR
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


def plot_epnp(d):
    p = os.path.join(d, "epnp.csv")
    if not os.path.exists(p):
        return
    data = rows(p)
    for metric, label, fname in [("rot_deg_median", "rotation error, median (deg)", "epnp_rotation.png"),
                                 ("trans_rel_median", "relative translation error, median", "epnp_translation.png")]:
        fig, axes = plt.subplots(1, 2, figsize=(13, 5))
        for ax, kind, n in [(axes[0], "rectangle", "4"), (axes[1], "points", "9")]:
            methods = sorted({r["method"] for r in data if r["data"] == kind and r["n"] == n})
            for m in methods:
                pts = [(num(r["sigma_px"]), num(r[metric])) for r in data
                       if r["data"] == kind and r["n"] == n and r["method"] == m]
                pts.sort()
                ax.plot([a for a, _ in pts], [b for _, b in pts], marker="o", label=m)
            ax.set_title(f"{kind}, n = {n} (640x480, f = 800)")
            ax.set_xlabel("Gaussian image noise (px)")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(d, fname), dpi=110)
        plt.close(fig)


def plot_fig8(d):
    p = os.path.join(d, "fig8.csv")
    if not os.path.exists(p):
        return
    data = rows(p)
    x = [num(r["distance_in"]) for r in data]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(x, [num(r["mean_pixel_error"]) for r in data], "o-", label="four-point, vs detected marker (as in the paper)")
    ax.plot(x, [num(r["mean_error_vs_true_projection"]) for r in data], "s--", label="four-point, vs true projection")
    ax.plot(x, [num(r["refined_mean_pixel_error"]) for r in data], "^-", label="refined, vs detected marker")
    ax.plot(x, [num(r["refined_mean_error_vs_true_projection"]) for r in data], "v--", label="refined, vs true projection")
    ax.set_xlabel("distance to nearest fiducial (in), from the estimated pose")
    ax.set_ylabel("mean pixel error of the fifth vertex")
    ax.set_title("Fig 8: fifth cube marker predicted from the pose of the top four")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(d, "fig8.png"), dpi=110)
    plt.close(fig)


def plot_fig6(d):
    p = os.path.join(d, "fig6.csv")
    if not os.path.exists(p):
        return
    data = rows(p)
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
    for ax, (mu, mv, fu, fv, title) in zip(axes, [
            ("measured_u", "measured_v", "filtered_u", "filtered_v", "rendered centroids"),
            ("noisy_u", "noisy_v", "noisy_filtered_u", "noisy_filtered_v", "centroids + 1.5 px noise")]):
        ax.plot([num(r["true_u"]) for r in data], [num(r["true_v"]) for r in data], "k-", lw=1, label="truth")
        ax.plot([num(r[mu]) for r in data], [num(r[mv]) for r in data], "o:", label="measured")
        ax.plot([num(r[fu]) for r in data], [num(r[fv]) for r in data], "s-", label="alpha-beta filtered")
        ax.set_title(f"Fig 6: fiducial 0, fast circular motion ({title})")
        ax.set_xlabel("u (px)")
        ax.set_ylabel("v (px)")
        ax.invert_yaxis()
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "fig6.png"), dpi=110)
    plt.close(fig)


def plot_table1(d):
    p = os.path.join(d, "table1.csv")
    if not os.path.exists(p):
        return
    data = [r for r in rows(p) if r.get("occluding_hand", "0") == "0"]
    fig, ax = plt.subplots(figsize=(6, 4))
    x = [r["distance_in"] for r in data]
    y = [num(r["percent_tracked"]) for r in data]
    ax.bar(x, y, color="tab:green", label="ours (synthetic)")
    ax.plot(x, [88.4, 87.4, 90.1, 87.6][: len(x)], "kD", label="paper (Table 1)")
    ax.set_ylim(80, 101)
    ax.set_xlabel("camera-target distance (in)")
    ax.set_ylabel("frames tracked (%)")
    ax.set_title("Table 1: percentage of frames tracked")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(os.path.join(d, "table1.png"), dpi=110)
    plt.close(fig)


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    d = sys.argv[1]
    plot_epnp(d)
    plot_fig8(d)
    plot_fig6(d)
    plot_table1(d)
    return 0


if __name__ == "__main__":
    sys.exit(main())
