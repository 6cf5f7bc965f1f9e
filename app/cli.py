"""``pcr-certify``: a thin command line over the library.

Each subcommand parses its arguments and calls one library function; all
the work (and every claim) lives in ``symbolic``, ``certify`` and
``regions``.  A user error (bad file, bad option, bad number, an output
path that cannot be written) is one line on stderr and exit status 2, never
a traceback, and is found before any long work starts.  Exit status 1: the
checker rejected a map (``verify``, ``report``, ``export --verify``);
``query`` answers with 0 (in the home aspect), 3 (not) or 4 (undecided).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from fractions import Fraction
from pathlib import Path

from . import __version__

EXIT_USAGE = 2


class UserError(Exception):
    """Something the user can fix; printed as one line, exit 2."""


# -- numbers and the parser -----------------------------------------------------------------

def _number(text: str) -> float:
    """What a user types for a real: any float Python reads (1e-5, -1.3E-05, .5, 1_000) or a fraction 1/8."""
    text = text.strip()
    try:
        return float(text)
    except ValueError:
        pass
    try:
        return float(Fraction(text))
    except (ValueError, ZeroDivisionError):
        raise ValueError(text) from None


def real(text: str) -> float:
    """An argparse type: a finite real number (fractions like 1/8 too)."""
    try:
        v = _number(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number such as 0.01, -1.3e-05 or 1/8, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


class _NegativeNumber:
    """argparse's test for 'a negative number, not an option' (its own misses -1.3e-05, -inf, -1/8)."""

    @staticmethod
    def match(text: str):
        if len(text) < 2 or text[0] != "-" or text[1] == "-":
            return None
        try:
            _number(text)
        except ValueError:
            return None
        return True


class Parser(argparse.ArgumentParser):
    """argparse with every float a user can type accepted, and each error on one line (exit 2)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NegativeNumber()

    def add_argument(self, *args, **kwargs):
        if kwargs.get("type") is float:        # one rule for every real option: finite, fractions allowed
            kwargs["type"] = real
        return super().add_argument(*args, **kwargs)

    def error(self, message):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _finite(values, flag):
    for v in values:
        if not math.isfinite(v):
            raise UserError(f"{flag}: expected finite numbers, got {v!r}")
    return values


def _positive(value, flag, what="a positive number"):
    if value is not None and not value > 0:
        raise UserError(f"{flag} {value!r}: expected {what}")
    return value


def _output(path, flag, suffixes=None, inputs=(), others=()):
    """Check, before any work, that ``path`` can be written: one line naming the option otherwise.

    A name with the right suffix, not a directory or a device, in an existing folder where a file
    can be created (probed with a temporary file, as the atomic writer will), and not one of the
    command's input files or another output.
    """
    if path is None:
        return None
    import tempfile

    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise UserError(f"{flag} {path}: expected a file name ending in {' or '.join(suffixes)}")
    if p.is_dir():
        raise UserError(f"{flag} {path}: expected a file to write, got a directory")
    if p.exists() and not p.is_file():
        raise UserError(f"{flag} {path}: expected a regular file to write, got a device or other special file")
    for other in inputs:
        if other is not None and p.exists() and Path(other).exists() and os.path.samefile(p, other):
            raise UserError(f"{flag} {path}: expected a new file, not the input {other}")
    for other in others:
        if other is not None and os.path.abspath(other) == os.path.abspath(p):
            raise UserError(f"{flag} {path}: expected a file of its own, not the same as another output")
    folder = p.parent
    if not folder.is_dir():
        raise UserError(f"{flag} {path}: expected an existing folder, {str(folder) or '.'} does not exist")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise UserError(f"{flag} {path}: expected a folder where files can be written "
                        f"({exc.strerror or type(exc).__name__})") from None
    return path


def _honour_umask(*paths):
    """Files the library wrote atomically (mode 0600) get the mode the umask asks for."""
    from pcr_certify.regions.export import honour_umask

    for path in paths:
        if path is not None and Path(path).is_file():
            honour_umask(path)


def _pose(values, flag="--pose"):
    return tuple(_finite(values, flag))


def _robot(path):
    from pcr_certify.regions.robot_file import RobotFileError, load_robot

    try:
        return load_robot(path)
    except RobotFileError as exc:
        raise UserError(str(exc)) from None


def cmd_designs(args) -> int:
    from pcr_certify.symbolic.designs import DESIGNS, leg_words

    print("The twelve legs (one continuum link F, two passive joints R/P, base to platform):")
    for w in leg_words():
        if w.rejected_because:
            print(f"  {w.word}  x  rejected: {w.rejected_because}")
        else:
            print(f"  {w.word}     {w.design_name}: {DESIGNS[w.word].chain}")
    print("\nThe nine designs: " + ", ".join(d.name for d in DESIGNS.values()))
    return 0


def cmd_derive(args) -> int:
    from pcr_certify.symbolic.derivation import derivation_text
    from pcr_certify.symbolic.designs import normalize_design_name

    try:
        word = normalize_design_name(args.design)
    except KeyError:
        raise UserError(f"{args.design}: expected a design such as 3-FRR (see 'pcr-certify designs')") from None
    print(derivation_text(word))
    return 0


def cmd_ik(args) -> int:
    from pcr_certify.symbolic.postures import working_modes

    robot = _robot(args.robot)
    pose = _pose(args.pose)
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
            print(f"  {list(m.postures)} -> {m.det_J:+.6e}{flag}")
    else:
        print("no working mode: some leg does not close at this pose")
    return 0


def _load_map(path):
    """The map in memory, or one line saying what is wrong with the file."""
    from pcr_certify.regions.mapfile import MapError, load_map

    try:
        return load_map(path)
    except MapError as exc:        # a flat X0 too (``read_head``): every command reading a map says so alike
        raise UserError(str(exc)) from None


def _box_arg(values, flag):
    lo_hi = list(_finite([float(v) for v in values], flag))
    box = [(lo_hi[2 * i], lo_hi[2 * i + 1]) for i in range(3)]
    for axis, (lo, hi) in zip(("x", "y", "phi"), box):
        if not lo < hi:
            raise UserError(f"{flag}: expected XLO XHI YLO YHI PHILO PHIHI with each lower < upper ({axis}: {lo} {hi})")
    return box


def _postures_arg(texts):
    modes = []
    for text in texts:
        try:
            idx = tuple(int(v) for v in text.split(","))
        except ValueError:
            idx = ()
        if len(idx) != 3 or min(idx) < 0:
            raise UserError(f"--postures {text}: expected three 0-based posture indices like 1,1,1")
        modes.append(idx)
    return modes


def _check_postures(robot, box, modes, samples: int = 3):
    """Refuse posture indices no leg reaches: the most roots each leg has at a grid of poses of X0 (floats).

    Floats only steer here: a sampled count can miss a posture that exists in a
    small part of X0, so the message says how the limit was found.
    """
    import itertools

    import numpy as np
    from pcr_certify.symbolic.postures import leg_roots

    grid = [np.linspace(lo, hi, samples) for lo, hi in zip(box.lo, box.hi)]
    poses = list(itertools.product(*grid)) + ([robot.home_pose] if box.contains(robot.home_pose) else [])
    most = [max(len(leg_roots(leg, p)) for p in poses) for leg in robot.legs]
    for idx in modes:
        for i, (j, n) in enumerate(zip(idx, most)):
            if j >= n:
                raise UserError(f"--postures {','.join(map(str, idx))}: expected 0-based indices below the number of "
                                f"postures of each leg in X0 (leg {i + 1} has at most {n} at {len(poses)} sampled poses, "
                                f"so indices 0 to {n - 1})")
    return modes


def cmd_run(args) -> int:
    from pcr_certify.certify.box import Box
    from pcr_certify.certify.parallel import default_workers
    from pcr_certify.jobs import certify_to_file, default_eps
    from pcr_certify.progress import progress_bar
    from pcr_certify.regions.checkpoint import CheckpointError
    from pcr_certify.regions.summary import summary_json, summary_text, volumes

    robot = _robot(args.robot)
    if args.type2_only:
        from pcr_certify.certify.kernel import pose_only

        if not pose_only(robot):
            raise UserError(f"--type2-only: expected a design whose det J ignores the postures "
                            f"(3-RFR, 3-RFP, 3-PFR), got {robot.design_name}")
    box = Box(*zip(*_box_arg(args.box, "--box"))) if args.box else Box(*zip(*robot.workspace))
    if args.eps is not None:
        if len(args.eps) not in (1, 3) or not all(e > 0 for e in args.eps):
            raise UserError("--eps " + " ".join(f"{e:g}" for e in args.eps) + ": expected one positive fraction of "
                            "X0's widths (e.g. 1/32) or three positive widths EX EY EPHI in m, m, rad")
        eps = tuple(w * args.eps[0] for w in box.widths) if len(args.eps) == 1 else tuple(args.eps)
    else:
        eps = default_eps(box)
    if not 16 <= args.precision <= 8192:      # escalation doubles it; maps above 16384 bits are refused
        raise UserError(f"--precision {args.precision}: expected 16 to 8192 bits")
    workers = args.workers if args.workers is not None else default_workers()
    if workers < 1:
        raise UserError(f"--workers {workers}: expected a positive number of processes")
    if args.scope == "home":
        for flag, given in (("--resume", args.resume), ("--type2-only", args.type2_only),
                            ("--postures", args.postures), ("--max-boxes", args.max_boxes),
                            ("--time-limit", args.time_limit)):
            if given:
                raise UserError(f"{flag}: expected --scope all (the home-aspect search grows one aspect, wave by "
                                f"wave; it does not take {flag})")
    _positive(args.time_limit, "--time-limit", "a positive number of seconds")
    _positive(args.max_boxes, "--max-boxes", "a positive number of boxes")
    _positive(args.checkpoint_every, "--checkpoint-every", "a positive number of seconds")
    postures = _postures_arg(args.postures) if args.postures else None
    if postures and not args.type2_only:
        _check_postures(robot, box, postures)
    _output(args.out, "--out", inputs=[args.robot])
    _output(args.npz, "--npz", suffixes=[".npz"], inputs=[args.robot], others=[args.out])
    _resume_note(args, robot, box, eps, postures)
    try:
        with progress_bar(enabled=not args.quiet, label=robot.design_name) as progress:
            m, _ = certify_to_file(
                robot, args.out, npz=args.npz, box=box, eps=eps,
                postures=postures, precision=args.precision,
                max_boxes=args.max_boxes, time_limit=args.time_limit, type2_only=args.type2_only,
                workers=workers, scheduler=args.scheduler, resume=args.resume, progress=progress,
                checkpoint_every=args.checkpoint_every, scope=args.scope)
    except CheckpointError as exc:
        raise UserError(str(exc)) from None
    except KeyboardInterrupt:
        print(f"pcr-certify: interrupted; the finished work is in {args.out}.checkpoint "
              "(run again with --resume)", file=sys.stderr)
        return 130
    vols = volumes(m.leaves, box.volume())
    analysis = aspects = None
    if args.aspect == "home":
        from pcr_certify.regions.report import analyse, analysis_json, analysis_text

        analysis = analyse(m, verify=False)
    elif args.aspect == "all":
        from pcr_certify.regions.aspect import aspects_report, aspects_text

        aspects = aspects_report(robot, m.leaves, m.root)
    if args.json:
        out = summary_json(m.run, vols, args.out, robot)
        if analysis is not None:
            out.update(analysis_json(analysis))
        if aspects is not None:
            out["aspects"] = aspects
        print(json.dumps(out, indent=1))
        return 0
    print(summary_text(m.run, vols, args.out, f"{robot.design_name} {robot.name}".rstrip()))
    if analysis is not None:
        print(analysis_text(analysis))
    if aspects is not None:
        print(aspects_text(aspects, float(m.root.volume())))
    return 0


def _resume_note(args, robot, box, eps, postures) -> None:
    """Say in one line what --resume will reuse (or that there is nothing); refuse to overwrite a checkpoint."""
    from pcr_certify.certify.engine import ENGINE_VERSION
    from pcr_certify.jobs import run_settings
    from pcr_certify.regions.checkpoint import CheckpointError, checkpoint_path, load_checkpoint

    checkpoint = checkpoint_path(args.out)
    if not args.resume:
        if checkpoint.exists():
            raise UserError(f"{checkpoint}: expected --resume to continue the interrupted run it holds "
                            "(or delete it to start afresh)")
        return
    if not checkpoint.exists():
        print(f"pcr-certify: --resume: no checkpoint {checkpoint} yet, so nothing to resume: starting from the "
              "beginning", file=sys.stderr)
        return
    settings = run_settings(box, eps, postures, args.precision, args.max_boxes, args.time_limit, args.type2_only,
                            scope=args.scope)
    try:
        frontier, finished, _ = load_checkpoint(checkpoint, robot, settings, box, ENGINE_VERSION)
    except CheckpointError as exc:
        raise UserError(str(exc)) from None
    boxes = sum(b for _, b in finished.values())
    done = sum(float(lf.box.volume()) for leaves, _ in finished.values() for lf in leaves) / float(box.volume())
    print(f"pcr-certify: resuming from {checkpoint}: {len(finished)} of {len(frontier)} subtrees done "
          f"({done:.1%} of X0, {boxes} boxes reused)", file=sys.stderr)


def _command_line(argv) -> str:
    import shlex

    return " ".join(shlex.quote(a) for a in ["pcr-certify", *argv])


def cmd_report(args) -> int:
    from pcr_certify.progress import Steps, leaf_bar
    from pcr_certify.regions.mapfile import MapError
    from pcr_certify.regions.report import analyse, write_report

    _output(args.out, "--out", suffixes=[".html", ".htm"], inputs=[args.map])
    _output(args.pdf, "--pdf", suffixes=[".pdf"], inputs=[args.map], others=[args.out])
    from pcr_certify.regions.zonecheck import read_zone_file

    for path in args.zone_file or ():
        try:
            read_zone_file(path)
        except MapError as exc:
            raise UserError(f"--zone-file {exc}") from None
    steps = Steps("report", enabled=not args.quiet)
    with steps.step("reading the map"):
        m = _load_map(args.map)
    try:
        from pcr_certify.certify.parallel import default_workers

        with leaf_bar(len(m.leaves), "report: verifying", enabled=not args.quiet and not args.no_verify) as bar:
            analysis = analyse(m, verify=not args.no_verify, workers=default_workers(), progress=bar,
                               command=_command_line(args.argv), step=steps.step, all_aspects=args.all_aspects,
                               zone_files=args.zone_file or ())
    except MapError as exc:
        raise UserError(str(exc)) from None
    with steps.step("pictures and " + ("the HTML and PDF files" if args.pdf else "the HTML file")):
        write_report(analysis, args.out, args.pdf)
    _honour_umask(args.out, args.pdf)
    print(f"report written to {args.out}" + (f" and {args.pdf}" if args.pdf else "")
          + f" ({analysis.verdict()})")
    return 1 if analysis.rejected else 0


def cmd_plot(args) -> int:
    from pcr_certify.regions import plots

    _output(args.out, "--out", suffixes=[".png", ".svg"], inputs=[args.map])
    pose = _pose(args.pose) if args.pose else None
    m = _load_map(args.map)
    phi = args.phi
    if phi is not None and not m.root.lo[2] <= phi <= m.root.hi[2]:
        raise UserError(f"--phi {phi!r}: expected an orientation inside the map's X0, "
                        f"{m.root.lo[2]!r} to {m.root.hi[2]!r} rad")
    mode = tuple(_postures_arg([args.mode])[0]) if args.mode else None
    if mode is not None and not m.type2_only and not any(md.postures == mode for lf in m.leaves for md in lf.modes):
        labels = sorted({md.postures for lf in m.leaves for md in lf.modes if md.postures is not None})
        raise UserError(f"--mode {args.mode}: expected a mode label the map holds ("
                        + (", ".join(",".join(map(str, lb)) for lb in labels[:12]) + (" ..." if len(labels) > 12 else "")
                           if labels else "it holds none") + ")")
    try:
        if args.kind == "robot":
            fig = plots.robot_figure(m.robot, pose or m.robot.home_pose)
        else:
            if phi is None:
                phi = m.robot.home_pose[2]
                if not m.root.lo[2] <= phi <= m.root.hi[2]:
                    raise UserError(f"{args.map}: the home orientation {phi!r} rad is outside X0: expected --phi")
            if args.kind == "slice":
                fig = plots.slice_figure(m, phi, mode=mode)
            elif args.kind == "aspect":
                from pcr_certify.regions.report import analyse

                a = analyse(m, verify=False)
                fig = plots.slice_figure(m, phi, mode=mode, aspect=a.aspect, zones=a.zones)
            elif args.kind == "postures":
                fig = plots.posture_count_figure(m, args.leg - 1, phi)
            else:
                fig = plots.singular_boxes_3d(m)
        plots.save(fig, args.out)
    except ValueError as exc:
        raise UserError(f"{args.map}: {exc}") from None
    print(f"{args.kind} picture written to {args.out}")
    return 0


def cmd_export(args) -> int:
    from pcr_certify.regions import export
    from pcr_certify.regions.mapfile import MapError

    if not (args.csv or args.vtu or args.zones):
        raise UserError("export: expected at least one of --csv FILE, --vtu FILE, --zones FILE")
    written = [args.csv, args.vtu, args.zones]
    _output(args.csv, "--csv", suffixes=[".csv"], inputs=[args.map], others=[args.vtu, args.zones])
    _output(args.vtu, "--vtu", suffixes=[".vtu"], inputs=[args.map], others=[args.csv, args.zones])
    _output(args.zones, "--zones", suffixes=[".json"], inputs=[args.map], others=[args.csv, args.vtu])
    m = _load_map(args.map)
    from pcr_certify.regions.report import analyse

    try:
        a = analyse(m, verify=args.verify)
    except MapError as exc:
        raise UserError(str(exc)) from None
    if args.csv:
        export.leaves_csv(m, args.csv, a.aspect)
    if args.vtu:
        export.leaves_vtu(m, args.vtu, a.aspect)
    if args.zones:
        export.zone_file(a, args.zones)
    print("written: " + ", ".join(p for p in written if p) + f" ({a.verdict()})")
    return 1 if a.rejected else 0


def cmd_sweep(args) -> int:
    from pcr_certify.certify.parallel import default_workers
    from pcr_certify.sweep import SweepError, load_sweep, run_sweep, sweep_figure, sweep_warnings, write_table

    try:
        candidates, opts = load_sweep(args.sweep)
    except SweepError as exc:
        raise UserError(str(exc)) from None
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers {args.workers}: expected a positive number of processes")
    if args.eps is not None and not 0 < args.eps <= 1:
        raise UserError(f"--eps {args.eps!r}: expected a fraction of each candidate's X0 in (0, 1], e.g. 1/8")
    _output(args.out, "--out", suffixes=[".csv"], inputs=[args.sweep])
    _output(args.plot, "--plot", suffixes=[".png", ".svg"], inputs=[args.sweep], others=[args.out])
    workers = args.workers or opts["workers"] or default_workers()
    eps = args.eps or opts["eps"]

    def progress(done, total, row):
        if not args.quiet:
            print(f"[{done}/{total}] {row['candidate']}: aspect {row['aspect_volume_fraction']:.2%} of X0, "
                  f"undecided {row['undecided_fraction']:.2%}, free disc {row['disc_lower_m'] * 1e3:.4g} mm "
                  f"({row['seconds']:.1f} s)", file=sys.stderr)

    rows = run_sweep(candidates, eps, workers, opts["zone_ratios"], progress, scope=args.scope or opts["scope"],
                     zone_tol=opts["zone_tol"])
    write_table(rows, args.out)
    if args.plot:
        from pcr_certify.regions.plots import save

        save(sweep_figure(rows), args.plot)
    _honour_umask(args.out, args.plot)
    warnings = sweep_warnings(rows, eps)
    for w in warnings:
        print(f"pcr-certify: warning: {w}", file=sys.stderr)
    if args.json:
        print(json.dumps({"table": args.out, "plot": args.plot, "eps": eps, "warnings": warnings,
                          "rows": [{k: r.get(k) for k in SWEEP_JSON_FIELDS} for r in rows]}, indent=1))
        return 0
    print(f"{'rank':>4}  {'candidate':<40} {'aspect':>8} {'undecided':>9} {'disc >= mm':>10} {'box >=':>8} "
          f"{'phi >= deg':>10}")
    for r in rows:
        print(f"{r['rank']:>4}  {r['candidate']:<40} {r['aspect_volume_fraction']:>8.2%} {r['undecided_fraction']:>9.2%} "
              f"{r['disc_lower_m'] * 1e3:>10.4g} {r['box_lower']:>8.4g} {math.degrees(r['orientation_lower_rad']):>10.4g}")
    print(f"largest certified home aspect: {rows[0]['candidate']}; table written to {args.out}"
          + (f", plot to {args.plot}" if args.plot else ""))
    return 0


SWEEP_JSON_FIELDS = ("rank", "candidate", "design", "parameters", "aspect_volume_fraction", "aspect_undecided_touching",
                     "undecided_fraction", "scope", "disc_lower_m", "disc_upper_m", "box_lower", "box_upper",
                     "orientation_lower_rad", "orientation_upper_rad", "zone_tol", "leaves", "seconds")


def cmd_verify(args) -> int:
    from pcr_certify.certify.parallel import default_workers, executor
    from pcr_certify.progress import leaf_bar
    from pcr_certify.regions.mapfile import MapError, stream_map
    from pcr_certify.regions.verify import VerifyError, verify_stream

    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers {args.workers}: expected a positive number of processes")
    if _zone_file(args.map):
        return _verify_zone(args)
    try:
        head, leaves = stream_map(args.map)       # one leaf at a time: maps need not fit in memory
        total = head.run.get("leaves") if isinstance(head.run, dict) else None
        with leaf_bar(total if isinstance(total, int) else None, "verifying", enabled=not args.quiet) as bar, \
                executor(args.workers or default_workers()) as ex:
            report = verify_stream(head, leaves, args.map, progress=bar, executor=ex)
    except MapError as exc:
        raise UserError(str(exc)) from None
    except VerifyError as exc:
        return _rejected(args, exc)
    if args.json:
        print(json.dumps({"map": args.map, "verified": True, "error": None, **report}, indent=1))
        return 0
    partial = " (a checkpoint: its leaves are disjoint but cover only part of X0)" if report["partial"] else ""
    print(f"{args.map}: verified: {report['leaves']} leaves of {report['design']}, every claim re-proven at "
          f"{report['precision']} bits{partial}")
    return 0


def _rejected(args, exc) -> int:
    """What ``verify`` says of a map or zone file the checker rejects: one line on stderr, exit 1."""
    if args.json:
        print(json.dumps({"map": args.map, "verified": False, "error": str(exc)}, indent=1))
    print(f"pcr-certify: REJECTED {args.map}: {exc}", file=sys.stderr)
    return 1


def _zone_file(path) -> bool:
    from pcr_certify.regions.mapfile import _sniff_schema
    from pcr_certify.regions.zonecheck import ZONE_SCHEMA

    return _sniff_schema(path) == ZONE_SCHEMA


def _verify_zone(args) -> int:
    """``verify ZONE.json``: the zone's map re-checked, then the zone's bounds re-proven from it."""
    from pcr_certify.certify.parallel import default_workers, executor
    from pcr_certify.regions.mapfile import MapError
    from pcr_certify.regions.verify import VerifyError
    from pcr_certify.regions.zonecheck import check_zone_file

    try:
        with executor(args.workers or default_workers()) as ex:
            report = check_zone_file(args.map, ex)
    except MapError as exc:
        raise UserError(str(exc)) from None
    except VerifyError as exc:
        return _rejected(args, exc)
    if args.json:
        print(json.dumps({"map": args.map, "verified": True, "error": None, **report}, indent=1))
        return 0
    up = "no upper bound claimed" if report["upper"] is None else f"upper bound {report['upper']!r} re-proven"
    print(f"{args.map}: verified: its map {report['zone_map']} ({report['leaves']} leaves of {report['design']}), the "
          f"{report['zone']} zone's lower bound {report['lower']!r} and {up}")
    return 0


def cmd_query(args) -> int:
    from pcr_certify.regions.aspect import home_aspect
    from pcr_certify.regions.query import answer, answer_json, describe

    pose = _pose(args.pose)
    m = _load_map(args.map)
    try:
        aspect = home_aspect(m.robot, m.leaves, m.root)
    except ValueError as exc:              # e.g. det J changes sign between regular leaves: a wrong map
        raise UserError(f"{args.map}: {exc}") from None
    entry = answer(m, pose, aspect)
    if entry is None:
        raise UserError(f"{args.map}: --pose {' '.join(map(repr, pose))}: expected a pose inside the map's X0 "
                        f"({', '.join(f'[{lo!r}, {hi!r}]' for lo, hi in zip(m.root.lo, m.root.hi))})")
    if args.json:
        print(json.dumps(answer_json(entry), indent=1))
    else:
        print(describe(entry))
    return entry.status


def cmd_upgrade(args) -> int:
    """A version 1 map certified again by this engine: same robot, box and settings, a pcr-region-map/2 map."""
    from pcr_certify.certify.parallel import default_workers
    from pcr_certify.jobs import certify_to_file
    from pcr_certify.regions.mapfile import MapError, version1_head
    from pcr_certify.regions.summary import summary_text, volumes

    try:
        robot, root, s = version1_head(args.map)
    except MapError as exc:
        raise UserError(str(exc)) from None
    m, _ = certify_to_file(robot, args.out, box=root, eps=tuple(s["eps"]),
                           postures=[tuple(p) for p in s["postures"]] if s.get("postures") else None,
                           precision=int(s.get("precision", 53)), type2_only=bool(s.get("type2_only")),
                           workers=args.workers or default_workers())
    print(summary_text(m.run, volumes(m.leaves, root.volume()), args.out, f"{robot.design_name} {robot.name}".rstrip()))
    return 0


def _curvatures_arg(robot, values, flag="--curvatures"):
    import math

    for i, (leg, k) in enumerate(zip(robot.legs, values)):
        lo, hi = leg.k_range
        if not (math.isfinite(k) and lo <= k <= hi):
            raise UserError(f"{flag}: leg {i + 1}: expected a curvature in the leg's limits [{lo:.9g}, {hi:.9g}] 1/m, "
                            f"got {k!r}")
    return tuple(values)


def _interval_text(lo, hi) -> str:
    return f"{0.5 * (lo + hi):+.12g} (+- {0.5 * (hi - lo):.1e})"


def cmd_fk(args) -> int:
    from pcr_certify.certify.fk import forward_kinematics

    robot = _robot(args.robot)
    kappas = _curvatures_arg(robot, args.curvatures)
    box = _box_arg(args.box, "--box") if args.box else robot.workspace
    mapped = _aspects_for(args.map, robot) if args.map else None
    result = forward_kinematics(robot, kappas, box)
    if mapped is not None:
        from pcr_certify.regions.aspect import aspect_of_pose

        for s in result.solutions:
            s.aspect = aspect_of_pose(*mapped, s.pose, kappas)
    if args.json:
        print(json.dumps({"design": robot.design_name, **result.as_json()}, indent=1))
        return 0
    print(f"{robot.design_name} {robot.name}".rstrip() + ": forward kinematics at curvatures "
          + ", ".join(f"{k:.9g}" for k in kappas) + " 1/m")
    print("box X0: " + "  ".join(f"{a} [{lo:.6g}, {hi:.6g}]" for a, (lo, hi) in zip(("x", "y", "phi"), result.box)))
    on_edge = sum(1 for s in result.solutions if s.in_box is None)
    if result.complete:
        print(f"{result.count} solution(s) in X0, the count proven complete ({result.boxes} boxes)")
    else:
        print(f"{result.count} solution(s) proven in X0" + (f", {on_edge} on its boundary within rounding" if on_edge else "")
              + (f"; {len(result.undecided)} box(es) undecided (a singular solution, det J = 0, may be there)"
                 if result.undecided else "") + "; the count is NOT proven complete")
    for u in result.undecided[:5]:
        print("  undecided: " + "  ".join(f"[{lo:.9g}, {hi:.9g}]" for lo, hi in u))
    for n, s in enumerate(result.solutions, start=1):
        where = "" if s.in_box else "  (on the boundary of X0)"
        print(f"[{n}] x = {_interval_text(*s.pose[0])} m, y = {_interval_text(*s.pose[1])} m, "
              f"phi = {_interval_text(*s.pose[2])} rad{where}")
        print("    the only solution in " + "  ".join(f"[{lo:.6g}, {hi:.6g}]" for lo, hi in s.unique_in))
        for i, p in enumerate(s.legs, start=1):
            idx = f"posture {p.index} of {p.roots}" if p.roots is not None else (
                f"posture {p.index}" if p.index is not None else "posture not proven")
            simple = "simple root" if p.simple else "NOT proven a simple root"
            stroke = "" if p.stroke is None else f", stroke {_interval_text(*p.stroke)} m"
            print(f"    leg {i}: {idx}, {simple}, k_{i} = {_interval_text(*p.k_entry)}{stroke}"
                  + (f"  ({p.note})" if p.note else ""))
        sign_text = {1: "> 0", -1: "< 0", 0: "sign NOT proven"}[s.det_sign]
        mode = f"working mode {list(s.mode)}" if s.mode is not None else "working mode not proven"
        print(f"    det J = {_interval_text(*s.det_J)}, {sign_text}; {mode}"
              + (f"; {s.aspect['text']}" if s.aspect else ""))
    return 0


def _aspects_for(path, robot=None):
    """The aspects of a map (for fk --map): one line on a bad map."""
    from pcr_certify.regions.aspect import all_aspects
    from pcr_certify.regions.mapfile import MapError, load_map

    try:
        region = load_map(path)
    except MapError as exc:
        raise UserError(str(exc)) from None
    if robot is not None and region.robot.design != robot.design:
        raise UserError(f"--map {path}: expected a map of {robot.design_name}, got one of {region.robot.design_name}")
    return all_aspects(region.robot, region.leaves, region.root), region.leaves


def cmd_path(args) -> int:
    from pcr_certify.certify.path import PathError, certify_path, read_path

    robot = _robot(args.robot)
    try:
        poses, times = read_path(args.path)
    except PathError as exc:
        raise UserError(str(exc)) from None
    kappas = _curvatures_arg(robot, args.curvatures) if args.curvatures else None
    try:
        result = certify_path(robot, poses, times, kappas)
    except PathError as exc:
        raise UserError(f"{args.path}: {exc}") from None
    if args.json:
        print(json.dumps({"design": robot.design_name, "path": str(args.path), **result.as_json()}, indent=1))
        return 0 if result.certified else 1
    label = "t" if times else "s"          # s = vertex index + fraction of the segment
    print(f"{robot.design_name} {robot.name}".rstrip() + f": path {args.path}, {len(poses)} poses")
    print(f"start postures {list(result.start_postures)}, det J {'> 0' if result.det_sign > 0 else '< 0'}"
          + ("" if times else "; s below = vertex index + fraction of the segment"))
    for p in result.points:
        print(f"  {label} = {p.t:.6g}: pose ({p.pose[0]:.6g}, {p.pose[1]:.6g}, {p.pose[2]:.6g}), curvatures "
              + ", ".join(_interval_text(*k) for k in p.curvatures))
    if result.certified:
        print(f"CERTIFIED: the whole path is regular in one working mode ({result.pieces} proven pieces)")
        return 0
    stop = result.stop
    print(f"STOPPED on segment {stop['segment'] + 1}, {label} in [{stop['t'][0]:.9g}, {stop['t'][1]:.9g}]: "
          f"{result.status}: {stop['reason']}")
    if "poses" in stop:
        print("  witness poses: " + "; ".join("(" + ", ".join(f"{v:.12g}" for v in p) + ")" for p in stop["poses"]))
    return 1


def cmd_aspects(args) -> int:
    from pcr_certify.regions.aspect import aspects_report, aspects_text
    from pcr_certify.regions.mapfile import MapError, load_map

    try:
        region = load_map(args.map)
    except MapError as exc:
        raise UserError(str(exc)) from None
    report = aspects_report(region.robot, region.leaves, region.root)
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print(f"{region.robot.design_name} {region.robot.name}".rstrip() + f": map {args.map}, {len(region.leaves)} leaves")
    print(aspects_text(report, float(region.root.volume())))
    return 0


def cmd_claims(args) -> int:
    from pcr_certify.certify.box import Box
    from pcr_certify.regions.claims import check_claims, claims_text, search_box

    robot = _robot(args.robot)
    if args.map:
        from pcr_certify.regions.mapfile import MapError, load_map

        try:
            region = load_map(args.map)
        except MapError as exc:
            raise UserError(str(exc)) from None
        if region.robot.design != robot.design:
            raise UserError(f"--map {args.map}: expected a map of {robot.design_name}, got one of "
                            f"{region.robot.design_name}")
        root, leaves = region.root, region.leaves
    else:
        root = Box(*zip(*_box_arg(args.box, "--box"))) if args.box else Box(*zip(*robot.workspace))
        if args.eps is not None and not 0 < args.eps <= 1:
            raise UserError(f"--eps {args.eps}: expected a fraction of X0 in (0, 1]")
        from pcr_certify.jobs import certify_robot

        eps = tuple(w * (args.eps or 1 / 8) for w in root.widths)
        region, _ = certify_robot(robot, root, eps, workers=args.workers or 1)
        leaves = region.leaves
    claims = check_claims(robot, leaves, root, symbolic=not args.no_sympy)
    if args.json:
        searched = search_box(robot, root)
        print(json.dumps({"design": robot.design_name, "X0": [list(b) for b in zip(root.lo, root.hi)],
                          "search_box": [list(b) for b in zip(searched.lo, searched.hi)], "claims": claims}, indent=1))
        return 0
    print(f"{robot.design_name} {robot.name}".rstrip() + ": the paper's Section 4 claims, on X0 = "
          + " x ".join(f"[{lo:.6g}, {hi:.6g}]" for lo, hi in zip(root.lo, root.hi)) + f" ({len(leaves)} leaves)")
    print(claims_text(claims))
    return 0


def cmd_zones(args) -> int:
    """A zone about a pose bracketed to a tolerance, written as a zone file and its map (both re-checkable)."""
    from pcr_certify.certify.box import Box
    from pcr_certify.certify.parallel import default_workers
    from pcr_certify.regions.mapfile import write_map
    from pcr_certify.regions.zonecheck import file_sha256, write_zone_file, zone_document
    from pcr_certify.zonejob import certify_zone, zone_robot

    robot = _robot(args.robot)
    _positive(args.tol, "--tol", "a positive relative tolerance such as 1e-4")
    if args.max_rounds < 1:
        raise UserError(f"--max-rounds {args.max_rounds}: expected a positive number of rounds")
    workers = args.workers if args.workers is not None else default_workers()
    if workers < 1:
        raise UserError(f"--workers {workers}: expected a positive number of processes")
    pose = _pose(args.pose) if args.pose else None
    postures = _postures_arg([args.postures])[0] if args.postures else None
    box = Box(*zip(*_box_arg(args.box, "--box"))) if args.box else Box(*zip(*robot.workspace))
    ratios = None
    if args.ratios:
        if args.kind != "box" or not all(r > 0 for r in args.ratios):
            raise UserError("--ratios: expected three positive ratios RX RY RPHI, with --kind box")
        ratios = tuple(args.ratios)
    map_out = args.map_out or str(Path(args.out).with_suffix("")) + ".map.json"
    _output(args.out, "--out", suffixes=[".json"], inputs=[args.robot])
    _output(map_out, "--map-out", inputs=[args.robot], others=[args.out])
    centre = pose or robot.home_pose
    if not box.contains(centre):
        raise UserError(f"--pose {' '.join(map(repr, centre))}: expected a centre inside the box searched "
                        + ", ".join(f"[{lo!r}, {hi!r}]" for lo, hi in zip(box.lo, box.hi)))
    try:
        zone_robot(robot, pose, postures)
    except ValueError as exc:
        raise UserError(str(exc)) from None

    def progress(rd):
        if not args.quiet:
            up = "none proven" if rd.upper is None else f"{rd.upper:.9g}"
            print(f"zones: round {len(run_rounds) + 1}: lower {rd.lower:.9g}, upper {up} ({rd.leaves} leaves, "
                  f"{rd.seconds:.1f} s)", file=sys.stderr)
        run_rounds.append(rd)

    run_rounds: list = []
    try:
        run = certify_zone(robot, args.kind, args.tol, pose, postures, box, ratios, max_rounds=args.max_rounds,
                           progress=progress, workers=workers)
    except ValueError as exc:
        print(f"pcr-certify: zones: {exc}", file=sys.stderr)
        return 1
    write_map(map_out, run.map)
    doc = zone_document(run, os.path.relpath(map_out, Path(args.out).parent or "."), file_sha256(map_out))
    write_zone_file(args.out, doc)
    if args.json:
        print(json.dumps(doc, indent=1))
        return 0 if run.reached else 1
    z = run.zone
    unit = {"disc": "m (radius)", "box": "(scale of the ratios)", "orientation": "rad (the nearer side)"}[z.kind]
    if z.upper is None:
        print(f"{z.kind} zone: free up to {z.lower!r} {unit}; no singular pose proven in the box searched")
    else:
        print(f"{z.kind} zone: free up to {z.lower!r}, a {z.detail.get('upper_from')} singularity proven within "
              f"{z.upper!r} {unit}: bracket {z.upper / z.lower - 1:.3g} (tolerance {args.tol:g}"
              + (", reached)" if run.reached else ", NOT reached)"))
    print(f"  {len(run.rounds)} rounds, {run.seconds:.1f} s; zone file {args.out}, its map {map_out} "
          f"(pcr-certify verify {args.out} re-checks both)")
    return 0 if run.reached else 1


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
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
    p.add_argument("--pose", nargs=3, type=float, required=True, metavar=("X", "Y", "PHI"), help="m, m, rad")
    p.add_argument("--json", action="store_true", help="machine-readable output (fields in the README)")
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("run", help="certify a robot's workspace box: write a region map")
    p.add_argument("robot", help="robot file (TOML)")
    p.add_argument("--box", nargs=6, type=float, metavar=("XLO", "XHI", "YLO", "YHI", "PHILO", "PHIHI"),
                   help="the box X0 (default: the robot file's workspace)")
    p.add_argument("--eps", nargs="+", type=float, metavar="EPS",
                   help="resolution: one number is a fraction of X0's width on every axis (default 1/32; fractions "
                        "like 1/8 are fine); three numbers EX EY EPHI are absolute widths in m, m, rad")
    p.add_argument("--postures", nargs="+", metavar="I,J,K", help="map only these working modes")
    p.add_argument("--precision", type=int, default=53, help="Arb working precision in bits (default 53)")
    p.add_argument("--max-boxes", type=int, help="stop after this many boxes (the rest: undecided)")
    p.add_argument("--time-limit", type=float, metavar="SECONDS",
                   help="stop after this many seconds (the rest: undecided)")
    p.add_argument("--out", required=True, help="the map file to write (JSON)")
    p.add_argument("--npz", help="also write the leaves as numpy arrays")
    p.add_argument("--workers", type=int, help="processes sharing the search (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a Dask scheduler (tcp://HOST:PORT), or 'local' for a LocalCluster (needs pcr-certify[dask])")
    p.add_argument("--resume", action="store_true", help="continue an interrupted run from OUT.checkpoint")
    p.add_argument("--checkpoint-every", type=float, default=5.0, metavar="SECONDS",
                   help="save the finished work to OUT.checkpoint this often (default 5; longer once a save "
                        "takes more than a twentieth of it)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--type2-only", action="store_true",
                   help="3-RFR, 3-RFP, 3-PFR: map det J's sign alone (it ignores the postures); much faster")
    p.add_argument("--json", action="store_true", help="print the summary as JSON (fields in the README)")
    p.set_defaults(func=cmd_run)

    p.add_argument("--scope", choices=["all", "home"], default="all",
                   help="what is resolved to eps: every working mode (all, the default), or only the home "
                        "aspect's edge (home: much faster where designs have many modes; other leaves stay coarse)")
    p.add_argument("--aspect", choices=["home", "all"],
                   help="after the run: the home aspect and the singularity-free zones about home (home), or "
                        "every generalized aspect and where two meet (all, as 'pcr-certify aspects')")

    p = sub.add_parser("report", help="the design verification report of a map (self-contained HTML, or PDF)")
    p.add_argument("map")
    p.add_argument("--out", required=True, help="the HTML file to write")
    p.add_argument("--pdf", help="also write a PDF")
    p.add_argument("--no-verify", action="store_true", help="skip re-proving the map (the report says so)")
    p.add_argument("--all-aspects", action="store_true",
                   help="list every generalized aspect, not only home's (tens of seconds on large maps)")
    p.add_argument("--zone-file", action="append", metavar="ZONE.json",
                   help="a zone bracketed to a tolerance (pcr-certify zones) to show, checked with its map; repeatable")
    p.add_argument("--quiet", action="store_true", help="no progress on the terminal")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("plot", help="a picture of a map or of its robot (PNG or SVG by the suffix of --out)")
    p.add_argument("map")
    p.add_argument("kind", choices=["slice", "aspect", "postures", "singular", "robot"], nargs="?", default="slice",
                   help="slice: leaves by status; aspect: the slice with the home aspect and the zones; postures: "
                        "number of postures of a leg; singular: the singular boxes in 3-D; robot: the robot at a pose")
    p.add_argument("--phi", type=float, help="slice orientation in rad (default: the home orientation)")
    p.add_argument("--mode", metavar="I,J,K", help="slice: colour by this mode label instead of the worst mode")
    p.add_argument("--leg", type=int, default=1, choices=[1, 2, 3], help="postures: which leg")
    p.add_argument("--pose", nargs=3, type=float, metavar=("X", "Y", "PHI"), help="robot: the pose (default home)")
    p.add_argument("--out", required=True, help="the picture to write (.png or .svg)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("export", help="a map for other tools: CSV of leaves, VTK hexahedra, the zone file")
    p.add_argument("map")
    p.add_argument("--csv", help="one row per leaf: box, summary, home aspect, postures, status per mode")
    p.add_argument("--vtu", help="the leaves as VTK hexahedra with status fields (ParaView; mm, mm, degrees)")
    p.add_argument("--zones", help="the certified zones about home as JSON, bounds rounded inward")
    p.add_argument("--verify", action="store_true", help="re-prove the map first (the zone file records it)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("sweep", help="certify many candidate designs; rank them by certified home aspect")
    p.add_argument("sweep", help="sweep file (TOML)")
    p.add_argument("--out", required=True, help="the table to write (CSV)")
    p.add_argument("--plot", help="also a picture of the ranking (PNG or SVG)")
    p.add_argument("--eps", type=float,
                   help="resolution as a fraction of each candidate's X0, e.g. 1/8 (default: the file's)")
    p.add_argument("--workers", type=int, help="processes (default: the file's, else all cores)")
    p.add_argument("--scope", choices=["home", "all"],
                   help="home: resolve only each candidate's home aspect, candidates side by side (the default); "
                        "all: every mode's full map, one candidate at a time (default: the file's)")
    p.add_argument("--quiet", action="store_true", help="no line per candidate on stderr")
    p.add_argument("--json", action="store_true", help="print the ranking as JSON (fields in the README)")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("verify", help="re-prove every claim of a region map, independently")
    p.add_argument("map")
    p.add_argument("--workers", type=int, help="processes checking leaves (default: all cores)")
    p.add_argument("--json", action="store_true", help="print the verdict as JSON (fields in the README)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("upgrade", help="certify a version 1 map's robot, box and settings again: a version 2 map")
    p.add_argument("map", help="a pcr-region-map/1 file")
    p.add_argument("--out", required=True, help="the new map (JSON lines, or .npz)")
    p.add_argument("--workers", type=int, help="processes sharing the search (default: all cores)")
    p.set_defaults(func=cmd_upgrade)

    p = sub.add_parser("query", help="is a pose in the home aspect? the map's entry for the leaf holding it "
                                     "(exit 0: in it, 3: not, 4: undecided)")
    p.add_argument("map")
    p.add_argument("--pose", nargs=3, type=float, required=True, metavar=("X", "Y", "PHI"), help="m, m, rad")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_query)
    p = sub.add_parser("fk", help="certified forward kinematics: every pose with given curvatures (assembly modes)")
    p.add_argument("robot", help="robot file (TOML)")
    p.add_argument("--curvatures", nargs=3, type=float, required=True, metavar=("K1", "K2", "K3"))
    p.add_argument("--box", nargs=6, type=float, metavar=("XLO", "XHI", "YLO", "YHI", "PHILO", "PHIHI"),
                   help="the box searched (default: the robot file's workspace)")
    p.add_argument("--map", help="a region map of the robot: say which aspect each solution lies in")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser("path", help="certify that the robot follows a path of poses in one working mode")
    p.add_argument("robot", help="robot file (TOML)")
    p.add_argument("path", help="CSV of poses x,y,phi (or t,x,y,phi), joined by straight segments")
    p.add_argument("--curvatures", nargs=3, type=float, metavar=("K1", "K2", "K3"),
                   help="the starting posture at the first pose (default: the home rule there)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_path)
    p = sub.add_parser("aspects", help="every generalized aspect of a map, and where two meet across a type I fold")
    p.add_argument("map")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_aspects)
    p = sub.add_parser("claims", help="check every claim of the paper's Section 4 on certified results")
    p.add_argument("robot", help="robot file (TOML)")
    p.add_argument("--box", nargs=6, type=float, metavar=("XLO", "XHI", "YLO", "YHI", "PHILO", "PHIHI"),
                   help="the box X0 to certify (default: the robot file's workspace)")
    p.add_argument("--eps", type=float, help="resolution as a fraction of X0 per axis (default 1/8: coarse, quick)")
    p.add_argument("--map", help="use this certified map instead of certifying")
    p.add_argument("--workers", type=int, help="processes for the certification (default 1)")
    p.add_argument("--no-sympy", action="store_true", help="skip the symbolic checks (SymPy, tens of seconds)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_claims)

    p = sub.add_parser("zones", help="a singularity-free zone about a pose, bracketed to a tolerance")
    p.add_argument("robot", help="robot file (TOML)")
    p.add_argument("--kind", choices=("disc", "box", "orientation"), default="disc",
                   help="disc in (x, y) at the centre's phi, box in (x, y, phi), or orientation range at the centre")
    p.add_argument("--tol", type=float, default=1e-3, help="stop when upper / lower - 1 <= TOL (default 1e-3)")
    p.add_argument("--pose", nargs=3, type=float, metavar=("X", "Y", "PHI"), help="the centre (default: home)")
    p.add_argument("--postures", help="the working mode at the centre, I,J,K as ik lists them (default: home's)")
    p.add_argument("--box", nargs=6, type=float, metavar=("XLO", "XHI", "YLO", "YHI", "PHILO", "PHIHI"),
                   help="where to look (default: the robot file's workspace); the zone stops at its edge")
    p.add_argument("--ratios", nargs=3, type=float, metavar=("RX", "RY", "RPHI"),
                   help="box zone: half widths per unit of scale (default: the box's half widths)")
    p.add_argument("--max-rounds", type=int, default=12, help="at most this many refinements (default 12)")
    p.add_argument("--workers", type=int, help="processes sharing each round's boxes (default: all cores)")
    p.add_argument("--out", required=True, help="the zone file (JSON)")
    p.add_argument("--map-out", help="the zone's map (default: the zone file's name with .map.json)")
    p.add_argument("--json", action="store_true", help="print the zone file")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=cmd_zones)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:              # --help, --version (0), or a usage error already said in one line (2)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    args.argv = argv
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
