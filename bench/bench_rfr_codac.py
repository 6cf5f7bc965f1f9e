"""Benchmark: det J of the untwisted 3-RFR, paved by Codac 2's SIVIA and by pcr-certify, in one run.

    python bench/bench_rfr_codac.py [n ...] [--full-up-to N]      (default: 32 64 128; full job up to 128)

For each n, the box x, y in [-0.12, 0.12], phi in [-pi/2, pi/2] is paved at
eps = side / n on each axis by

* Codac 2 ``sivia`` on the same det J (cofactor-expanded; see
  ``bench/codac_side.py``), run in a child process because importing codac
  switches the process's floating-point rounding mode;
* pcr-certify's engine on the same robot with ``type2_only`` (det J of 3-RFR
  does not depend on the postures), every claim proven in Arb;
* and pcr-certify's full job on it (postures, type I and type II of every
  working mode: more than Codac is asked), whose time is set against Codac's;

and prints wall times, their ratio, leaf counts, the volume each leaves not
proven sign-definite ("undecided" for Codac's boundary; "type2 + undecided"
for ours, type2 being proven to contain det J = 0), and the oracle: the
fraction of the finest cells that truly meet det J = 0, estimated by dense
sampling, for the same stopping rule as each engine (ours: log2 n cuts per
axis at 127/256; Codac's: cut at 0.49 while wider than eps).  No paving with
that stopping rule can leave less than its oracle undecided.

The machine is shared and noisy: compare the ratios, not the seconds.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from codac_side import BENCH_BOX, oracle_boundary_fraction  # noqa: E402
from pcr_certify.certify.box import Box  # noqa: E402
from pcr_certify.jobs import certify_robot  # noqa: E402
from pcr_certify.regions.robot_file import load_robot  # noqa: E402

CODAC_CHILD = """
import json, sys
sys.path.insert(0, {here!r})
from codac_side import codac_pave
r = codac_pave({box!r}, {eps!r}, audit=False)
print(json.dumps({{k: r[k] for k in ("seconds", "leaves", "boundary_fraction", "codac_version")}}))
"""


def codac(box, eps) -> dict:
    out = subprocess.run([sys.executable, "-c", CODAC_CHILD.format(here=str(HERE), box=box, eps=eps)],
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def ours(robot, box, eps, type2_only: bool = True) -> dict:
    """Our map of the box: det J's sign alone (type2_only), or the full job (postures, type I and II)."""
    root = Box(*zip(*box))
    t = time.perf_counter()
    m, stats = certify_robot(robot, root, eps, type2_only=type2_only, workers=1)
    seconds = time.perf_counter() - t
    V = root.volume()
    if type2_only:
        vol = {s: Fraction(0) for s in ("regular", "type2", "undecided")}
        for lf in m.leaves:
            vol[str(lf.modes[0].status)] += lf.box.volume() / V
    else:     # the volume where det J's sign is proven: leaves where every mode with postures is regular
        vol = {"regular": Fraction(0), "type2": Fraction(0), "undecided": Fraction(0)}
        for lf in m.leaves:
            statuses = {str(md.status) for md in lf.modes}
            key = "regular" if statuses <= {"regular", "unreachable"} else "type2" if "type2" in statuses else \
                "undecided"
            vol[key] += lf.box.volume() / V
    return {"seconds": seconds, "leaves": len(m.leaves), "boxes": stats["boxes"],
            **{f"{k}_fraction": float(v) for k, v in vol.items()}}


def main(argv) -> int:
    max_full = 128
    if "--full-up-to" in argv:
        i = argv.index("--full-up-to")
        max_full = int(argv[i + 1])
        argv = argv[:i] + argv[i + 2:]
    ns = [int(a) for a in argv] or [32, 64, 128]
    robot = load_robot(HERE / "3-RFR-untwisted.toml")
    print(f"# {' '.join(['python', 'bench/bench_rfr_codac.py', *map(str, ns)])}   (cpus: {os.cpu_count()})")
    print("# box x, y in [-0.12, 0.12], phi in [-pi/2, pi/2]; eps = side/n per axis; times are wall seconds")
    header = (f"{'n':>4} {'codac s':>8} {'ours s':>7} {'speed-up':>8} {'full s':>7} {'full/codac':>10} "
              f"{'codac leaves':>12} {'our leaves':>10} {'codac undec.':>12} {'ours undec.':>11} {'(proven t2)':>11} "
              f"{'oracle ours':>11} {'ours/oracle':>11} {'oracle codac':>12} {'codac/oracle':>12}")
    print(header)
    for n in ns:
        eps = tuple((hi - lo) / n for lo, hi in BENCH_BOX)
        c = codac(BENCH_BOX, eps)
        o = ours(robot, BENCH_BOX, eps)
        full = ours(robot, BENCH_BOX, eps, type2_only=False) if n <= max_full else None
        oracle_ours = oracle_boundary_fraction(BENCH_BOX, n, grid="pcr-certify")["fraction"]
        oracle_codac = oracle_boundary_fraction(BENCH_BOX, n, grid="codac-eps")["fraction"]
        not_regular = o["type2_fraction"] + o["undecided_fraction"]
        full_s = f"{full['seconds']:>7.2f} {c['seconds'] / full['seconds']:>9.2f}x" if full else f"{'-':>7} {'-':>10}"
        print(f"{n:>4} {c['seconds']:>8.2f} {o['seconds']:>7.2f} {c['seconds'] / o['seconds']:>7.1f}x {full_s} "
              f"{c['leaves']:>12} {o['leaves']:>10} {c['boundary_fraction']:>12.3%} {not_regular:>11.3%} "
              f"{o['type2_fraction']:>11.3%} {oracle_ours:>11.3%} {not_regular / oracle_ours:>10.2f}x "
              f"{oracle_codac:>12.3%} {c['boundary_fraction'] / oracle_codac:>11.2f}x", flush=True)
    print("# undecided: volume not proven of one sign (Codac: boundary leaves; ours: type2, proven to hold a")
    print("# singularity, plus undecided).  oracle: cells of the engine's own finest grid that meet det J = 0.")
    print(f"# Codac {c['codac_version']}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
