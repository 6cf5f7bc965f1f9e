"""Design sweeps: many candidate robots certified, ranked by their certified home aspect and zones.

A sweep file (TOML)::

    [sweep]
    robots = ["../examples/3-RFR.toml", "../examples/3-FRR.toml"]   # candidates as they are, and/or
    base = "../examples/3-FRR.toml"                                  # one base robot, varied by:
    eps = 0.03125          # resolution, a fraction of X0 per axis (default 1/32)
    scope = "home"         # "home" (default): resolve only each home aspect; "all": every mode's full map
    workers = 2            # default: all cores
    zone_ratios = [0.03, 0.03, 0.3]   # optional: the box zone's aspect ratios
    zone_tol = 1e-3        # optional: each zone bracketed to this tolerance (``pcr-certify zones``), not the map's grid

    [parameters]           # with base: the grid of every combination
    link_length = [0.16, 0.18, 0.20]                     # a list, or
    platform_radius = { from = 0.04, to = 0.06, steps = 3 }   # a grid

Parameters are keys of the robot file's ``[geometry]`` table (link_length,
platform_radius, base_radius, twist_deg, rigid_length,
link_angle_offset_deg, prismatic_angle_offset_deg).  Each candidate is a
certification of its own workspace box; the table gives its aspect's
certified volume (and the undecided volume touching it), the three zone
lower bounds and their proven upper bounds.  Ranked by aspect volume, then
disc radius.

The ranking asks one question of each candidate, the size of its home
aspect, so by default (``scope = "home"``) each candidate's map resolves
only that (``certify.homesearch``: the aspect's edge cut down to eps, the
other modes of the boxes cut for it left undecided), and the candidates,
each one process, share the workers (a single candidate's home search has
them all).  Its undecided volume is then the
undecided volume touching the aspect, where a finer eps would let it grow.
``scope = "all"`` maps every mode of each candidate in turn, on all the
workers, and counts every leaf with an undecided mode.
"""

from __future__ import annotations

import csv
import io
import itertools
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

from pcr_certify.certify.box import Box
from pcr_certify.certify.data import Status
from pcr_certify.certify.parallel import as_completed, executor
from pcr_certify.regions.aspect import home_aspect
from pcr_certify.regions.export import write_file
from pcr_certify.regions.robot_file import RobotFileError, load_robot, robot_from_dict
from pcr_certify.regions.zones import zones as find_zones

from .jobs import certify_robot
from .zonejob import certify_zone

__all__ = ["SweepError", "Candidate", "load_sweep", "run_sweep", "write_table", "sweep_figure", "sweep_warnings"]

UNDECIDED_WARNING = 0.25   # a candidate with more of X0 undecided than this: its rank says little
DEFAULT_EPS = 1 / 32
SCOPES = ("home", "all")

SWEEP_KEYS = {"robots", "base", "eps", "workers", "zone_ratios", "scope", "zone_tol"}
PARAMETERS = ("link_length", "platform_radius", "base_radius", "twist_deg", "rigid_length",
              "link_angle_offset_deg", "prismatic_angle_offset_deg")
COLUMNS = ("rank", "candidate", "design", "parameters", "aspect_volume_fraction", "aspect_undecided_touching",
           "disc_lower_m", "disc_upper_m", "box_lower", "box_upper", "orientation_lower_rad",
           "orientation_upper_rad", "zone_tol", "undecided_fraction", "scope", "leaves", "seconds")


class SweepError(ValueError):
    """A sweep file that cannot be used, said in one line."""


@dataclass
class Candidate:
    label: str
    robot: object
    parameters: dict


def _expand(path: Path, key: str, spec) -> list[float]:
    if isinstance(spec, list) and spec and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in spec):
        return [float(v) for v in spec]
    if isinstance(spec, dict) and set(spec) == {"from", "to", "steps"}:
        a, b, n = spec["from"], spec["to"], spec["steps"]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (a, b)) and isinstance(n, int) \
                and not isinstance(n, bool) and 1 <= n <= 10_000:
            return [float(a)] if n == 1 else [a + (b - a) * i / (n - 1) for i in range(n)]
    raise SweepError(f"{path}: parameters.{key}: expected a list of numbers or {{from, to, steps}} "
                     f"(steps a whole number from 1 to 10000)")


def load_sweep(path) -> tuple[list[Candidate], dict]:
    """The candidates of a sweep file and its settings (eps, workers, zone_ratios, scope)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SweepError(f"{path}: (file): expected a readable sweep file ({type(exc).__name__})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SweepError(f"{path}: (syntax): expected TOML ({exc})") from None
    sweep = data.get("sweep")
    if not isinstance(sweep, dict):
        raise SweepError(f"{path}: sweep: expected a [sweep] table")
    extra = set(sweep) - SWEEP_KEYS
    if extra or set(data) - {"sweep", "parameters"}:
        raise SweepError(f"{path}: {sorted(extra or set(data) - {'sweep', 'parameters'})[0]}: expected one of "
                         f"{sorted(SWEEP_KEYS)} in [sweep], or a [parameters] table")
    eps = sweep.get("eps", DEFAULT_EPS)
    workers = sweep.get("workers")
    scope = sweep.get("scope", "home")
    if scope not in SCOPES:
        raise SweepError(f"{path}: sweep.scope: expected one of {', '.join(repr(s) for s in SCOPES)}")
    if not isinstance(eps, (int, float)) or isinstance(eps, bool) or not 0 < eps <= 1:
        raise SweepError(f"{path}: sweep.eps: expected a fraction of X0 in (0, 1]")
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool) or workers < 1):
        raise SweepError(f"{path}: sweep.workers: expected a positive whole number")
    ratios = sweep.get("zone_ratios")
    if ratios is not None and (not isinstance(ratios, list) or len(ratios) != 3
                               or not all(isinstance(v, (int, float)) and v > 0 for v in ratios)):
        raise SweepError(f"{path}: sweep.zone_ratios: expected three positive numbers")
    zone_tol = sweep.get("zone_tol")
    if zone_tol is not None and (not isinstance(zone_tol, (int, float)) or isinstance(zone_tol, bool)
                                 or not 0 < zone_tol < 1):
        raise SweepError(f"{path}: sweep.zone_tol: expected a relative tolerance in (0, 1)")
    candidates: list[Candidate] = []
    robots = sweep.get("robots", [])
    if not isinstance(robots, list) or not all(isinstance(r, str) for r in robots):
        raise SweepError(f"{path}: sweep.robots: expected a list of robot file paths")
    for r in robots:
        candidates.append(Candidate(Path(r).stem, _robot(path.parent / r), {}))
    params = data.get("parameters", {})
    if not isinstance(params, dict):
        raise SweepError(f"{path}: parameters: expected a table")
    if params and "base" not in sweep:
        raise SweepError(f"{path}: sweep.base: expected a base robot file for [parameters]")
    if "base" in sweep:
        if not isinstance(sweep["base"], str):
            raise SweepError(f"{path}: sweep.base: expected a robot file path")
        base_path = path.parent / sweep["base"]
        try:
            base = tomllib.loads(base_path.read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
            _robot(base_path)     # says what is wrong with it, in one line
            raise
        if params and "geometry" not in base:
            raise SweepError(f"{base_path}: geometry: expected the symmetric [geometry] table to vary")
        grids = {}
        for key, spec in params.items():
            if key not in PARAMETERS:
                raise SweepError(f"{path}: parameters.{key}: expected one of {', '.join(PARAMETERS)}")
            grids[key] = _expand(path, key, spec)
        for values in itertools.product(*grids.values()) if grids else [()]:
            chosen = dict(zip(grids, values))
            d = {**base, "geometry": {**base.get("geometry", {}), **chosen}} if chosen else base
            label = Path(sweep["base"]).stem + "".join(f" {k}={v:g}" for k, v in chosen.items())
            try:
                robot = robot_from_dict(d, base_path)
            except RobotFileError as exc:
                raise SweepError(f"{path}: candidate {label}: {exc}") from None
            candidates.append(Candidate(label, robot, chosen))
    if not candidates:
        raise SweepError(f"{path}: sweep: expected robots or a base robot")
    return candidates, {"eps": float(eps), "workers": workers, "zone_ratios": ratios, "scope": scope,
                        "zone_tol": None if zone_tol is None else float(zone_tol)}


def _robot(p: Path):
    try:
        return load_robot(p)
    except RobotFileError as exc:
        raise SweepError(str(exc)) from None


def run_sweep(candidates: list[Candidate], eps: float, workers: int = 1, zone_ratios=None, progress=None,
              scope: str = "home", zone_tol: float | None = None) -> list[dict]:
    """Certify every candidate over its own workspace; one row per candidate, ranked.

    ``scope="home"``: the candidates share the ``workers`` processes, one each (a single candidate
    has them all); ``"all"``: one after another, each on all of them.  The rows are the same either way,
    apart from their seconds, in whatever order the candidates finish.  ``zone_tol``: each candidate's three
    zones bracketed to that tolerance about home (``zonejob.certify_zone``) instead of read off its map.
    """
    rows: list[dict] = []

    def record(row):
        rows.append(row)
        if progress is not None:
            progress(len(rows), len(candidates), row)

    if scope == "home" and len(candidates) > 1:
        with executor(min(workers, len(candidates))) as ex:
            futures = [ex.submit(candidate_row, c, eps, zone_ratios, scope, 1, zone_tol) for c in candidates]
            for fut in as_completed(ex, futures):
                record(fut.result())
    else:
        for c in candidates:
            record(candidate_row(c, eps, zone_ratios, scope, workers, zone_tol))
    rows.sort(key=lambda r: (-r["aspect_volume_fraction"], -r["disc_lower_m"], r["candidate"]))
    for rank, r in enumerate(rows, start=1):
        r["rank"] = rank
    return rows


def candidate_row(c: Candidate, eps: float, zone_ratios, scope: str, workers: int, zone_tol=None) -> dict:
    """One candidate certified over its own workspace (a task of its own): its row of the table."""
    t = time.perf_counter()
    root = Box(*zip(*c.robot.workspace))
    m, stats = certify_robot(c.robot, root, tuple(w * eps for w in root.widths), workers=workers, scope=scope)
    leaves = m.leaves
    asp = home_aspect(c.robot, leaves, root)
    if asp is None:
        z = {}
    elif zone_tol is None:
        z = find_zones(c.robot, asp, leaves, root, ratios=zone_ratios)
    else:
        # the same three zones, each bracketed to the tolerance by its own search instead of read off the map
        # (its file is not kept: ``pcr-certify zones`` writes one a checker re-proves)
        z = {kind: certify_zone(c.robot, kind, zone_tol, box=root, ratios=zone_ratios, workers=workers).zone
             for kind in ("disc", "box", "orientation")}
    if scope == "home":
        # the other modes of the boxes cut for the aspect were left undecided on purpose: what
        # counts is the undecided volume touching the aspect, where a finer eps lets it grow
        undecided = asp.undecided_touching if asp is not None else 1
    else:
        undecided = sum((lf.box.volume() for lf in leaves if any(m.status == Status.UNDECIDED for m in lf.modes)),
                        start=0) / root.volume()
    return {"candidate": c.label, "design": c.robot.design_name,
            "parameters": " ".join(f"{k}={v:g}" for k, v in c.parameters.items()),
            "aspect_volume_fraction": float(asp.volume) if asp else 0.0,
            "aspect_undecided_touching": float(asp.undecided_touching) if asp else 0.0,
            "disc_lower_m": z["disc"].lower if z else 0.0, "disc_upper_m": z["disc"].upper if z else None,
            "box_lower": z["box"].lower if z else 0.0, "box_upper": z["box"].upper if z else None,
            "orientation_lower_rad": z["orientation"].lower if z else 0.0,
            "orientation_upper_rad": z["orientation"].upper if z else None, "zone_tol": zone_tol,
            "undecided_fraction": float(undecided), "scope": scope, "leaves": stats["leaves"],
            "seconds": round(time.perf_counter() - t, 2), "_parameters": c.parameters}


def _fraction(eps: float) -> str:
    inverse = 1 / eps
    return f"1/{inverse:g}" if abs(inverse - round(inverse)) < 1e-9 else f"{eps:g}"


def sweep_warnings(rows: list[dict], eps: float) -> list[str]:
    """Where the ranking means little: candidates mostly undecided, and neighbours the undecided volume could swap.

    A candidate's home aspect could grow into its undecided volume at a finer
    eps, never past it; so rank r over rank r + 1 is settled only when their
    certified volumes differ by more than the lower one's undecided volume.
    """
    out = []
    for r in rows:
        if r["undecided_fraction"] > UNDECIDED_WARNING:
            out.append(f"{r['candidate']}: {r['undecided_fraction']:.0%} of X0 is undecided at eps = {_fraction(eps)}, "
                       f"so its rank ({r['rank']}) means little: try a smaller --eps")
    unsettled = [(a, b) for a, b in zip(rows, rows[1:])
                 if a["aspect_volume_fraction"] < b["aspect_volume_fraction"] + b["undecided_fraction"]]
    if unsettled:
        pairs = ", ".join(f"{a['rank']}-{b['rank']}" for a, b in unsettled[:8]) + (" ..." if len(unsettled) > 8 else "")
        out.append(f"{len(unsettled)} of {len(rows) - 1} neighbouring ranks are not settled by the certified volumes "
                   f"(the lower candidate's undecided volume exceeds the difference): ranks {pairs}")
    return out


def write_table(rows: list[dict], path) -> None:
    def write(fh):
        text = io.StringIO()
        w = csv.DictWriter(text, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in COLUMNS})
        fh.write(text.getvalue().encode())
    write_file(Path(path), write)


def sweep_figure(rows: list[dict]):
    """The certified aspect volume and disc radius against the swept parameter (or per candidate)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.add_subplot()
    swept = sorted({k for r in rows for k in r["_parameters"]})
    if len(swept) == 1:
        key = swept[0]
        order = sorted(rows, key=lambda r: r["_parameters"][key])
        xs = [r["_parameters"][key] for r in order]
        ax.plot(xs, [r["aspect_volume_fraction"] for r in order], "o-", label="home aspect (fraction of X0)")
        ax.set_xlabel(key)
    else:
        order = sorted(rows, key=lambda r: r["rank"])
        xs = list(range(len(order)))
        ax.bar(xs, [r["aspect_volume_fraction"] for r in order], label="home aspect (fraction of X0)")
        ax.set_xticks(xs, [r["candidate"] for r in order], rotation=45, ha="right", fontsize="small")
    ax.set_ylabel("certified home aspect, fraction of X0")
    ax2 = ax.twinx()
    ax2.plot(xs, [r["disc_lower_m"] * 1e3 for r in order], "s--", color="black", label="free disc radius (mm)")
    ax2.set_ylabel("certified free disc radius about home [mm]")
    fig.legend(loc="outside upper right", fontsize="small")
    return fig
