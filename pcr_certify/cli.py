"""``pcr-certify``: a thin command line over the library.

Each subcommand parses its arguments and calls one library function; all
the work (and every claim) lives in ``symbolic``, ``certify`` and
``regions``.  A user error (bad file, bad option) is one line on stderr and
exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys

from . import __version__

EXIT_USAGE = 2


class UserError(Exception):
    """Something the user can fix; printed as one line, exit 2."""


def _robot(path):
    from regions.robot_file import RobotFileError, load_robot

    try:
        return load_robot(path)
    except RobotFileError as exc:
        raise UserError(str(exc)) from None


def cmd_designs(args) -> int:
    from symbolic.designs import DESIGNS, leg_words

    print("The twelve legs (one continuum link F, two passive joints R/P, base to platform):")
    for w in leg_words():
        if w.rejected_because:
            print(f"  {w.word}  x  rejected: {w.rejected_because}")
        else:
            print(f"  {w.word}     {w.design_name}: {DESIGNS[w.word].chain}")
    print("\nThe nine designs: " + ", ".join(d.name for d in DESIGNS.values()))
    return 0


def cmd_derive(args) -> int:
    from symbolic.derivation import derivation_text
    from symbolic.designs import normalize_design_name

    try:
        word = normalize_design_name(args.design)
    except KeyError:
        raise UserError(f"{args.design}: expected a design such as 3-FRR (see 'pcr-certify designs')") from None
    print(derivation_text(word))
    return 0


def cmd_ik(args) -> int:
    from symbolic.postures import working_modes

    robot = _robot(args.robot)
    pose = tuple(args.pose)
    analysis = working_modes(robot, pose)
    if args.json:
        out = {"design": robot.design_name, "pose": list(pose),
               "legs": [[p.as_json() for p in leg] for leg in analysis.legs],
               "modes": [m.as_json() for m in analysis.modes]}
        print(json.dumps(out, indent=2))
        return 0
    print(f"{robot.design_name} {robot.name}".rstrip())
    print(f"pose x = {pose[0]:.6g} m, y = {pose[1]:.6g} m, phi = {pose[2]:.6g} rad")
    for i, leg in enumerate(analysis.legs, start=1):
        print(f"leg {i}: {len(leg)} posture(s)")
        for j, p in enumerate(leg):
            extra = "" if p.stroke is None else f"  stroke = {p.stroke:+.6g} m"
            joints = "  ".join(f"{n} = {v:+.4f} rad" for n, v in p.revolute.items())
            limits = "" if p.within_limits else "  OUTSIDE LIMITS"
            print(f"  [{j}] kappa = {p.kappa:+.6f} 1/m  k_{i} = {p.k:+.6e}{extra}  {joints}{limits}")
    if analysis.modes:
        print(f"working modes ({len(analysis.modes)}): postures -> det J")
        for m in analysis.modes:
            flag = "" if m.within_limits else "  (outside limits)"
            print(f"  {m.postures} -> {m.det_J:+.6e}{flag}")
    else:
        print("no working mode: some leg does not close at this pose")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pcr-certify",
        description="Certified singularity maps of planar 3-DOF parallel continuum robots.")
    parser.add_argument("--version", action="version", version=f"pcr-certify {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("designs", help="list the twelve legs and the nine designs")
    p.set_defaults(func=cmd_designs)

    p = sub.add_parser("derive", help="print a design's closure, J row, K entry and det J")
    p.add_argument("design", help="e.g. 3-FRR")
    p.set_defaults(func=cmd_derive)

    p = sub.add_parser("ik", help="leg postures and working modes at one pose (floats)")
    p.add_argument("robot", help="robot file (TOML)")
    p.add_argument("--pose", nargs=3, type=float, required=True, metavar=("X", "Y", "PHI"))
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_ik)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UserError as exc:
        print(f"pcr-certify: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("pcr-certify: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.: not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
