"""Benchmark: what a map costs after the run: verify time against the run's, bytes per leaf, report time and memory.

    python bench/bench_maps.py ROBOT.toml [--box XLO XHI YLO YHI PHILO PHIHI] [--eps FRACTION] [--workers N]
                               [--scope all|home] [--report]

Certifies the robot (its workspace, or the box) and writes the map in both
forms; then, each in a child process so that time and peak memory are its
own: ``pcr-certify verify`` of the JSON-lines map and of the ``.npz`` one,
and with ``--report`` ``pcr-certify report --no-verify``.  Prints seconds,
the ratio verify / run, bytes per leaf of each form, and peak memory.
The issue's figures: verify within a third of the run, under 400 bytes a
leaf in the binary form, report under 10 s and 500 MB on the 3-RFR example.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def child(args: list[str]) -> tuple[float, float]:
    """(wall seconds, peak memory in MB of that process itself) of one pcr-certify command."""
    t = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "pcr_certify.cli", *args], stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"pcr-certify {' '.join(args)} failed with exit status {proc.returncode}")
    return time.perf_counter() - t, usage.ru_maxrss / 1024


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("robot")
    p.add_argument("--box", nargs=6, type=float)
    p.add_argument("--eps", type=float, default=1 / 32)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--scope", choices=["all", "home"], default="all")
    p.add_argument("--report", action="store_true")
    args = p.parse_args(argv)
    print(f"# python bench/bench_maps.py {' '.join(sys.argv[1:])}   (cpus: {os.cpu_count()}, "
          f"load: {os.getloadavg()[0]:.1f})")
    with tempfile.TemporaryDirectory() as d:
        out, npz = Path(d) / "m.json", Path(d) / "m.npz"
        run = ["run", args.robot, "--out", str(out), "--npz", str(npz), "--eps", str(args.eps), "--workers",
               str(args.workers), "--quiet", "--scope", args.scope]
        if args.box:
            run += ["--box", *map(str, args.box)]
        run_s, run_mb = child(run)
        from pcr_certify.regions.mapfile import stream_map

        head, leaves = stream_map(out)
        n = sum(1 for _ in leaves)
        verify_s, verify_mb = child(["verify", str(out), "--workers", str(args.workers)])
        verify_npz_s, _ = child(["verify", str(npz), "--workers", str(args.workers)])
        print(f"run {run_s:.1f} s ({n} leaves, {run_mb:.0f} MB); verify {verify_s:.1f} s = {verify_s / run_s:.2f} of "
              f"the run ({verify_mb:.0f} MB), from the .npz {verify_npz_s:.1f} s")
        print(f"bytes per leaf: JSON lines {out.stat().st_size / n:.0f}, npz {npz.stat().st_size / n:.0f}")
        if args.report:
            report_s, report_mb = child(["report", str(out), "--no-verify", "--out", str(Path(d) / "r.html")])
            print(f"report {report_s:.1f} s, peak {report_mb:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
