#!/usr/bin/env python3
"""Distance backends compared on random poses, with a plot: the grabber of the bundled crane at
random poses near the paper scene's scanned obstacle, every backend against brute force.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/validate_backends.py --poses 500 -o backends.png

Exits with status 1 when an exact point backend (eobb, eobb_refined) disagrees with brute force.
"""

import argparse
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import craneguard as cg  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXACT = ("eobb", "eobb_refined")  # point backends that must equal brute force within the margin


def random_poses(env_points, count, rng):
    """Poses of the grabber's frame around random environment points: from inside to beyond the margin."""
    poses = np.tile(np.eye(4), (count, 1, 1))
    for k in range(count):
        q = rng.normal(size=4)
        w, x, y, z = q / np.linalg.norm(q)
        poses[k, :3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
        offset = rng.normal(size=3)
        offset[2] = abs(offset[2])
        poses[k, :3, 3] = env_points[rng.integers(len(env_points))] + 0.5 * offset
    return poses


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=500, help="random poses of the grabber")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--margin", type=float, default=0.3, help="m")
    parser.add_argument("--backends", default=",".join(b for b in ("eobb", "eobb_refined", "brute", "fcl")))
    parser.add_argument("-o", "--output", default="validate_backends.png", help="the plot (PNG)")
    args = parser.parse_args()

    grabber = cg.load_object_file(str(ROOT / "models/hiab_xs033/meshes/grabber.stl"))  # points + mesh
    environment = cg.environment_from_scene(cg.load_scene(str(ROOT / "models/scenes/paper.yaml")))
    poses = random_poses(environment.cloud.points, args.poses, np.random.default_rng(args.seed))

    names = [n for n in args.backends.split(",") if n]
    if "brute" not in names:
        names.append("brute")
    found = cg.backend_names()
    results, seconds = {}, {}
    for name in names:
        if name not in found:
            print(f"{name}: not found (found: {', '.join(found)})", file=sys.stderr)
            return 1
        backend = cg.create_backend({"backend": name, "margin": args.margin})
        pair = backend.add_pair(backend.add_object(grabber), backend.add_object(environment))
        start = time.perf_counter()
        results[name] = backend.query_many(pair, poses, np.eye(4))
        seconds[name] = (time.perf_counter() - start) / len(poses)

    truth = results["brute"]
    near = truth["status"] == int(cg.DistanceStatus.within_margin)
    print(f"{len(poses)} poses, {near.sum()} within the {args.margin} m margin by brute force")
    print(f"{'backend':<14}{'within':>8}{'max |d - d_brute| (m)':>24}{'false negatives':>17}{'us/query':>10}")
    ok = True
    for name in names:
        r = results[name]
        mine = r["status"] == int(cg.DistanceStatus.within_margin)
        both = near & mine
        err = float(np.max(np.abs(r["distance"][both] - truth["distance"][both]))) if both.any() else 0.0
        false_negatives = int(np.sum(near & ~mine))
        print(f"{name:<14}{mine.sum():>8}{err:>24.6f}{false_negatives:>17}{seconds[name] * 1e6:>10.1f}")
        if name in EXACT and (err != 0.0 or false_negatives):
            ok = False

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5))
    for name in names:
        both = near & (results[name]["status"] == int(cg.DistanceStatus.within_margin))
        ax.scatter(truth["distance"][both], results[name]["distance"][both], s=8, label=name)
    ax.plot([0, args.margin], [0, args.margin], "k--", lw=0.8)
    ax.set_xlabel("brute force distance (m)")
    ax.set_ylabel("backend distance (m)")
    ax.set_title("grabber vs scanned environment")
    ax.legend()
    bx.bar(names, [seconds[n] * 1e6 for n in names])
    bx.set_yscale("log")
    bx.set_ylabel("mean time per query (µs)")
    bx.set_title(f"{len(poses)} random poses")
    fig.tight_layout()
    fig.savefig(args.output, dpi=100)
    print(f"plot: {args.output}")
    if not ok:
        print("an exact backend disagrees with brute force", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
