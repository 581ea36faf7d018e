#!/usr/bin/python3
"""Plots a craneguard run folder (craneguard simulate -o RUN_DIR): the TCP path with the
environment points in top and side views (the paper's Fig. 4-5), the clearance over time, and the
query time over time. Writes path.png, clearance.png and timing.png into the folder.

    /usr/bin/python3 scripts/plot_run.py RUN_DIR [RUN_DIR_WITHOUT_AVOIDANCE]
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    out = {}
    for k in rows[0] if rows else []:
        try:
            out[k] = np.array([float(r[k]) for r in rows])
        except ValueError:  # a column of words (trajectory.csv's `filter`)
            out[k] = np.array([r[k] for r in rows])
    return out


def read_ply(path):
    data = open(path, "rb").read()
    start = data.index(b"end_header\n") + len(b"end_header\n")
    return np.frombuffer(data[start:], dtype="<f4").reshape(-1, 3)


def save_atomically(fig, path):
    """Writes the figure beside its destination and renames it into place: a failed or
    interrupted plot never leaves a partial PNG (the C++ writers do the same: include/craneguard/io/atomic_output.h)."""
    temp = os.path.join(os.path.dirname(path), "." + os.path.basename(path) + ".tmp-%d" % os.getpid())
    try:
        fig.savefig(temp, dpi=90, format="png")
        with open(temp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(temp, path)
    finally:
        if os.path.exists(temp):
            os.remove(temp)


def main():
    run = sys.argv[1]
    other = sys.argv[2] if len(sys.argv) > 2 else None
    traj = read_csv(os.path.join(run, "trajectory.csv"))
    timing = read_csv(os.path.join(run, "timing.csv"))
    env = read_ply(os.path.join(run, "environment.ply"))
    summary = json.load(open(os.path.join(run, "summary.json")))
    straight = read_csv(os.path.join(other, "trajectory.csv")) if other else None

    fig, (top, side) = plt.subplots(1, 2, figsize=(13, 5.5))
    for ax, (i, j), title in ((top, ("x", "y"), "top view"), (side, ("x", "z"), "side view")):
        ax.scatter(env[:, "xyz".index(i)], env[:, "xyz".index(j)], s=0.5, c="0.65", label="environment points")
        for goal in np.unique(traj["goal"]):
            m = traj["goal"] == goal
            ax.plot(traj["tcp_" + i][m], traj["tcp_" + j][m], lw=2, label=f"TCP to goal {int(goal)}")
        if straight is not None:
            ax.plot(straight["tcp_" + i], straight["tcp_" + j], "k--", lw=1, label="without avoidance")
        ax.plot(traj["tcp_" + i][0], traj["tcp_" + j][0], "go", ms=8, label="start")
        ax.set_xlabel(f"{i} [m]")
        ax.set_ylabel(f"{j} [m]")
        ax.set_aspect("equal")
        ax.set_title(title)
    top.legend(loc="best", fontsize=8)
    status = "COLLISION" if summary["collided"] else "collision-free"
    fig.suptitle(f"{summary['scenario']} ({summary['backend']}): {status}, "
                 f"min clearance {summary['judge_min_clearance_m']:.3f} m")
    fig.tight_layout()
    save_atomically(fig, os.path.join(run, "path.png"))

    fig, ax = plt.subplots(figsize=(10, 4))
    ax.plot(traj["t"], traj["judge_clearance_m"], label="judge: link meshes vs true scene")
    b = traj["backend_min_m"]
    ax.plot(traj["t"][b >= 0], b[b >= 0], ".", ms=2, label=f"backend ({summary['backend']}) within margin")
    if straight is not None:
        ax.plot(straight["t"], straight["judge_clearance_m"], "k--", lw=1, label="judge, without avoidance")
    ax.axhline(0, color="r", lw=1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("clearance [m]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_atomically(fig, os.path.join(run, "clearance.png"))

    fig, ax = plt.subplots(figsize=(10, 4))
    ax.plot(timing["t"], timing["query_us"], lw=0.8, label="all pairs, one cycle")
    ax.axhline(10000, color="r", lw=1, label="10 ms control period")
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("query time [us]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_atomically(fig, os.path.join(run, "timing.png"))


if __name__ == "__main__":
    main()
