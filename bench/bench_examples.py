"""Benchmark: the nine example robots mapped at the default eps, every mode, two designs at a time.

    python bench/bench_examples.py [--eps FRACTION] [--workers N] [DESIGN ...]

Prints, per design, the wall time, the leaves, and the volume of X0 left
undecided, both as leaves with any undecided mode and averaged over modes;
then the total wall time of the whole batch.  Targets (issue 3): all nine
in under 10 minutes on 2 cores, under 5 % undecided each.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

DESIGNS = ["RFR", "RRF", "RFP", "RPF", "PFR", "PRF", "FRR", "FRP", "FPR"]


def one(word: str, eps_fraction: float | None, workers: int = 1):
    from pcr_certify.certify.box import Box
    from pcr_certify.jobs import DEFAULT_EPS_FRACTION, certify_robot
    from pcr_certify.regions.robot_file import load_robot
    from pcr_certify.regions.summary import volumes

    robot = load_robot(ROOT / "examples" / f"3-{word}.toml")
    root = Box(*zip(*robot.workspace))
    frac = eps_fraction or DEFAULT_EPS_FRACTION
    t = time.perf_counter()
    m, stats = certify_robot(robot, root, tuple(w * frac for w in root.widths), workers=workers)
    seconds = time.perf_counter() - t
    leaves = m.leaves
    v = volumes(leaves, root.volume())
    return {"design": robot.design_name, "seconds": seconds, "boxes": stats["boxes"], "leaves": len(leaves),
            "undecided_leaves": float(v["by_leaf"].get("undecided", 0)),
            "undecided_modes": float(v["mode_average"].get("undecided", 0)),
            "regular_leaves": float(v["by_leaf"].get("regular", 0)), "eps": frac}


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("designs", nargs="*", default=DESIGNS)
    p.add_argument("--eps", type=float, help="fraction of X0 per axis (default: the engine's default)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = p.parse_args(argv)
    cmd = " ".join(["python", "bench/bench_examples.py", *sys.argv[1:]])
    print(f"# {cmd}   (cpus: {os.cpu_count()}, workers: {args.workers})")
    print(f"{'design':<7} {'eps':>7} {'seconds':>8} {'boxes':>7} {'leaves':>7} {'regular':>8} "
          f"{'undecided (leaves)':>19} {'undecided (modes)':>18}")
    t = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        for r in pool.map(one, args.designs, [args.eps] * len(args.designs)):
            print(f"{r['design']:<7} {r['eps']:>7.4f} {r['seconds']:>8.1f} {r['boxes']:>7} {r['leaves']:>7} "
                  f"{r['regular_leaves']:>8.2%} {r['undecided_leaves']:>19.2%} {r['undecided_modes']:>18.2%}",
                  flush=True)
    print(f"# total wall time {time.perf_counter() - t:.1f} s for {len(args.designs)} designs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
