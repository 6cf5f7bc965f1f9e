"""Benchmark: zones to a tolerance (``pcr-certify zones``) for the nine example robots, one after another.

    python bench/bench_zones.py [--tol T] [--kind disc|box|orientation ...] [--workers N] [DESIGN ...]

Per design and kind: wall seconds, rounds, the last round's leaves, the
bracket (upper / lower - 1) against the tolerance, what the upper bound is
(type I or II), how the lower bound was proven (``via``: the map's home
aspect, or for a disc or a box the legs' own coordinates, ``certify.legzone``), and
the zone checker's time on the result
(``regions.zonecheck``: the map re-verified and the bounds re-proven).  For
comparison, the bracket the 1/32 map of the same box would give is the
issue's figure (about 9 % for the 3-RFR disc); no peer tool computes a
certified zone, so there is no Codac column.
The machine is shared and noisy: the figures are wall seconds of this one run.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DESIGNS = ["RFR", "RRF", "RFP", "RPF", "PFR", "PRF", "FRR", "FRP", "FPR"]


def main() -> None:
    from pcr_certify.regions.mapfile import write_map
    from pcr_certify.regions.robot_file import load_robot
    from pcr_certify.regions.zonecheck import check_zone_file, file_sha256, write_zone_file, zone_document
    from pcr_certify.zonejob import certify_zone

    p = argparse.ArgumentParser()
    p.add_argument("designs", nargs="*", default=DESIGNS)
    p.add_argument("--tol", type=float, default=1e-3)
    p.add_argument("--kind", nargs="+", default=["disc", "orientation"], choices=["disc", "box", "orientation"])
    p.add_argument("--max-rounds", type=int, default=12)
    p.add_argument("--workers", type=int, default=1, help="processes sharing each zone's boxes (default 1)")
    args = p.parse_args()
    print(f"zones to tol {args.tol:g}, kinds {' '.join(args.kind)}; reproduce: python bench/bench_zones.py "
          f"--tol {args.tol:g} --kind {' '.join(args.kind)} --workers {args.workers} {' '.join(args.designs)}", flush=True)
    print(f"{'design':<7} {'kind':<12} {'seconds':>8} {'rounds':>6} {'leaves':>7} {'lower':>14} {'upper':>14} "
          f"{'bracket':>9} {'from':>5} {'via':>4} {'check s':>8}", flush=True)
    total = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for word in args.designs:
            robot = load_robot(ROOT / "examples" / f"3-{word}.toml")
            for kind in args.kind:
                t = time.perf_counter()
                try:
                    run = certify_zone(robot, kind, args.tol, max_rounds=args.max_rounds, workers=args.workers)
                except ValueError as exc:
                    print(f"3-{word:<5} {kind:<12} {'-':>8} {exc}", flush=True)
                    continue
                seconds = time.perf_counter() - t
                total += seconds
                z = run.zone
                map_path = Path(tmp) / f"{word}-{kind}.map.json"
                write_map(map_path, run.map)
                zone_path = Path(tmp) / f"{word}-{kind}.json"
                write_zone_file(zone_path, zone_document(run, map_path.name, file_sha256(map_path)))
                t = time.perf_counter()
                check_zone_file(zone_path)
                check = time.perf_counter() - t
                bracket = "-" if z.upper is None else f"{z.upper / z.lower - 1:.2e}"
                print(f"3-{word:<5} {kind:<12} {seconds:>8.1f} {len(run.rounds):>6} {run.rounds[-1].leaves:>7} "
                      f"{z.lower:>14.9g} {z.upper if z.upper is not None else '-':>14} {bracket:>9} "
                      f"{z.detail.get('upper_from') or '-':>5} {z.detail.get('lower_from', 'map'):>4} {check:>8.1f}"
                      + ("" if run.reached else "  NOT REACHED"),
                      flush=True)
    print(f"total {total:.1f} s", flush=True)


if __name__ == "__main__":
    sys.exit(main())
