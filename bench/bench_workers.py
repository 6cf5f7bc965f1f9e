"""Benchmark: speed-up of N workers over 1, and the overhead of the Dask path over the local pool.

    python bench/bench_workers.py [--robot examples/3-FRR.toml] [--eps FRACTION] [--workers N]

One job (the robot's workspace at the given eps), run four ways in this one
process: in-process (1 worker), a local process pool of N, a Dask
LocalCluster of N worker processes, each timed from the call to the map in
hand (the cluster's start-up is timed separately).  The maps are compared
leaf for leaf.  The machine is shared: read the ratios, not the seconds.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pcr_certify.certify.box import Box  # noqa: E402
from pcr_certify.jobs import certify_robot  # noqa: E402
from pcr_certify.regions.mapfile import leaf_json  # noqa: E402
from pcr_certify.regions.robot_file import load_robot  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--robot", default=str(ROOT / "examples" / "3-FRR.toml"))
    p.add_argument("--eps", type=float, default=1 / 16)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    print(f"# python bench/bench_workers.py {' '.join(sys.argv[1:])}   (cpus: {os.cpu_count()})")
    robot = load_robot(args.robot)
    root = Box(*zip(*robot.workspace))
    eps = tuple(w * args.eps for w in root.widths)

    def timed(**kw):
        t = time.perf_counter()
        _, leaves, stats = certify_robot(robot, root, eps, **kw)
        return time.perf_counter() - t, json.dumps([leaf_json(lf) for lf in leaves]), stats

    t1, ref, stats = timed(workers=1)
    print(f"{robot.design_name} at eps {args.eps:g} of X0: {stats['leaves']} leaves, {stats['boxes']} boxes")
    print(f"1 worker (in process)     {t1:8.2f} s")
    tn, maps, _ = timed(workers=args.workers)
    print(f"{args.workers} workers (process pool) {tn:8.2f} s   speed-up {t1 / tn:.2f}x   same map: {maps == ref}")

    from dask.distributed import LocalCluster

    t = time.perf_counter()
    cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None)
    startup = time.perf_counter() - t
    try:
        td, mapd, _ = timed(workers=args.workers, scheduler=cluster.scheduler_address)
    finally:
        cluster.close()
    print(f"{args.workers} workers (Dask)         {td:8.2f} s   overhead over the pool {td / tn - 1:+.1%}   "
          f"same map: {mapd == ref}   (cluster start-up {startup:.2f} s, not included)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
