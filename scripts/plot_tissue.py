#!/usr/bin/python3
"""Fig 9-like plots of the layered tissue haptics (issue 16 part 4), from tp_tissue_haptics's CSVs.

Usage: scripts/plot_tissue.py OUT_DIR
  OUT_DIR/tissue_path.csv  -> OUT_DIR/tissue_path.png: force on the probe along the path that
                              presses the skin, goes through it and reaches the bone.
  OUT_DIR/tissue_press.csv -> OUT_DIR/tissue_press.png: the 40 000 N/m bone press on the simulated
                              WAM with and without the passivity controller.
"""
import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = Path(sys.argv[1])
    p = read(out / "tissue_path.csv")
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(p["travel_mm"], p["force_N"], "k-", label="force pushing the probe back (N)")
    travel, skin, bone = p["travel_mm"], p["skin_depth_mm"], p["bone_depth_mm"]
    t_skin = next((t for t, d in zip(travel, skin) if d > 0), None)
    t_bone = next((t for t, d in zip(travel, bone) if d > 0), None)
    if t_skin is not None:
        ax.axvline(t_skin, color="tab:orange", ls="--", label="skin surface reached")
    if t_bone is not None:
        ax.axvline(t_bone, color="tab:blue", ls="--", label="bone surface reached")
    ax.set_xlabel("probe travel along the path (mm)")
    ax.set_ylabel("force (N)")
    ax.set_title("Probe path through the CT: soft skin, then stiff bone (10 mm/s, 1 kHz)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(out / "tissue_path.png", dpi=120)

    q = read(out / "tissue_press.csv")
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for pc, style, name in ((0, "r-", "without passivity controller"),
                            (1, "g-", "with passivity controller")):
        idx = [i for i, v in enumerate(q["passivity"]) if int(v) == pc]
        t = [q["t"][i] for i in idx]
        axes[0].plot(t, [q["z_mm"][i] for i in idx], style, lw=0.8, label=name)
        axes[1].plot(t, [q["force_N"][i] for i in idx], style, lw=0.8, label=name)
    axes[0].set_ylabel("probe height (mm)")
    axes[0].axhline(-6.0, color="gray", ls=":", lw=0.8, label="bone surface + probe radius")
    axes[0].set_ylim(-9.5, -4.0)
    axes[1].set_ylabel("force on the probe, up (N)")
    axes[1].set_ylim(-5, 40)
    axes[1].set_xlabel("t (s)")
    axes[0].set_title("6 N press onto 40 000 N/m bone, simulated WAM at 1 kHz")
    for a in axes:
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "tissue_press.png", dpi=120)
    print(f"plot_tissue: wrote {out / 'tissue_path.png'} and {out / 'tissue_press.png'}")


if __name__ == "__main__":
    main()
