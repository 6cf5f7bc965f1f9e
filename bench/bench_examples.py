"""Benchmark: the nine example robots over their own workspace, one after another, each on N workers.

    python bench/bench_examples.py [--eps FRACTION] [--workers N] [--scope all|home] [--box XLO XHI YLO YHI PHILO PHIHI]
                                   [--stroke LEG LO HI ...] [DESIGN ...]

Per design: wall seconds, CPU seconds (the run's process and its workers),
boxes, leaves, the volume of X0 left undecided
(as leaves with any undecided mode, and averaged over each leaf's modes),
the home aspect's volume and the undecided volume touching it (its error
bar), and the verifier's time on the map.  Then the total.  ``--box`` runs
every design over the same box instead of its own workspace (the issue's
3-FRR box: --box -0.06 0.06 -0.06 0.06 -0.5236 0.5236).  ``--stroke LEG LO HI``
limits leg LEG's (1-3) slider to [LO, HI] m, for the designs with one (engine
26's figures: --stroke 1 0 0.2 --stroke 2 -0.2 0 --eps 0.0625 --workers 1 PRF).

The machine is shared and noisy: the figures are those of this one run.  CPU
seconds are noisy too: one serial map (3-FRR over the quarter x, y < 0 of the
issue's box at eps side/16, side/16, side/32) took 79.4 s to 102.4 s of CPU in
four runs of the same computation (2026-12-25), so a difference under about
25 % between single runs says nothing; compare work counted (boxes, leaves,
enclosures evaluated) or many runs in turn.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

DESIGNS = ["RFR", "RRF", "RFP", "RPF", "PFR", "PRF", "FRR", "FRP", "FPR"]


def cpu_seconds() -> float:
    """CPU seconds of this process and of its children that have ended (a run's pool is shut down, and its
    workers waited for, before ``certify_robot`` returns)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def one(word: str, eps_fraction: float, workers: int, scope: str, box=None, strokes=None) -> dict:
    from pcr_certify.certify.box import Box
    from pcr_certify.certify.parallel import executor
    from pcr_certify.jobs import certify_robot
    from pcr_certify.regions.aspect import home_aspect
    from pcr_certify.regions.robot_file import load_robot
    from pcr_certify.regions.summary import volumes
    from pcr_certify.regions.verify import verify_document

    robot = load_robot(ROOT / "examples" / f"3-{word}.toml")
    if strokes:
        robot = robot.with_stroke_limits(strokes)
    root = Box(*zip(*(box or robot.workspace)))
    t, c = time.perf_counter(), cpu_seconds()
    m, stats = certify_robot(robot, root, tuple(w * eps_fraction for w in root.widths), workers=workers, scope=scope)
    seconds, cpu = time.perf_counter() - t, cpu_seconds() - c
    v = volumes(m.leaves, root.volume())
    asp = home_aspect(robot, m.leaves, root)
    t = time.perf_counter()
    with executor(workers) as ex:
        verify_document(m, ex)
    verify_seconds = time.perf_counter() - t
    return {"design": robot.design_name, "seconds": seconds, "cpu": cpu, "boxes": stats["boxes"], "leaves": len(m.leaves),
            "undecided_leaves": float(v["by_leaf"].get("undecided", 0)),
            "undecided_modes": float(v["mode_average"].get("undecided", 0)),
            "aspect": float(asp.volume) if asp else 0.0,
            "aspect_error": float(asp.undecided_touching) if asp else 0.0, "verify": verify_seconds}


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("designs", nargs="*", default=DESIGNS)
    p.add_argument("--eps", type=float, default=1 / 32, help="fraction of X0 per axis (default 1/32)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--scope", choices=["all", "home"], default="all")
    p.add_argument("--box", nargs=6, type=float, help="one box for every design (default: each one's workspace)")
    p.add_argument("--stroke", nargs=3, action="append", metavar=("LEG", "LO", "HI"), default=[],
                   help="limit leg LEG's (1-3) slider to [LO, HI] m (prismatic designs only)")
    args = p.parse_args(argv)
    strokes = {}
    for leg, lo, hi in args.stroke:
        if leg not in ("1", "2", "3"):
            p.error(f"--stroke: a leg 1, 2 or 3, got {leg!r}")
        try:
            strokes[int(leg) - 1] = (float(lo), float(hi))
        except ValueError:
            p.error(f"--stroke: numbers LO HI, got {lo!r} {hi!r}")
    if strokes:
        from pcr_certify.regions.robot_file import load_robot
        for word in args.designs:
            try:
                load_robot(ROOT / "examples" / f"3-{word}.toml").with_stroke_limits(strokes)
            except ValueError as e:
                p.error(f"--stroke: {e}")
    box = None if args.box is None else [(args.box[2 * i], args.box[2 * i + 1]) for i in range(3)]
    print(f"# python bench/bench_examples.py {' '.join(sys.argv[1:])}   (cpus: {os.cpu_count()}, "
          f"workers: {args.workers}, load: {os.getloadavg()[0]:.1f})")
    print(f"{'design':<7} {'seconds':>8} {'cpu s':>7} {'boxes':>7} {'leaves':>7} {'undecided':>10} {'undec/mode':>10} "
          f"{'aspect':>7} {'+-':>6} {'verify s':>8}")
    t = time.perf_counter()
    for word in args.designs:
        r = one(word, args.eps, args.workers, args.scope, box, strokes)
        print(f"{r['design']:<7} {r['seconds']:>8.1f} {r['cpu']:>7.1f} {r['boxes']:>7} {r['leaves']:>7} "
              f"{r['undecided_leaves']:>10.2%} "
              f"{r['undecided_modes']:>10.2%} {r['aspect']:>7.1%} {r['aspect_error']:>6.2%} {r['verify']:>8.1f}",
              flush=True)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(f"# total wall time {time.perf_counter() - t:.1f} s for {len(args.designs)} designs; peak memory: this "
          f"process {peak:.0f} MB, the largest worker {child:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
