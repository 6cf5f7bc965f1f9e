"""The design verification report: one self-contained HTML file (and optionally a PDF) per map.

It states the robot and its parameters, the run's settings, the result of
the independent verifier, the volumes per status and mode, the home aspect,
the three zones with their lower and upper bounds, the pictures, and the
checks of the paper's claims.  Everything in it is computed from the map
file alone, so a reviewer can regenerate it.
"""

from __future__ import annotations

import base64
import html
import io
from dataclasses import dataclass, field
from pathlib import Path

from pcr_certify.certify.box import Box

from .aspect import home_aspect
from .claims import check_claims
from .mapfile import atomic_write
from .summary import volumes
from .zones import zones as find_zones

__all__ = ["Analysis", "analyse", "analysis_json", "analysis_text", "write_report"]


@dataclass
class Analysis:
    """What the report says about a map, computed once."""

    doc: dict
    robot: object
    root: Box
    leaves: list
    volumes: dict
    aspect: object | None
    zones: dict = field(default_factory=dict)
    claims: list = field(default_factory=list)
    verification: str | None = None     # None: not run; "verified: ..." or "REJECTED: ..."


def analyse(m, verify: bool = True, ratios=None, workers: int = 1) -> Analysis:
    """Everything the report says of a map (a ``regions.mapfile.RegionMap``), computed once."""
    from . import plots

    robot, root, leaves = m.robot, m.root, m.leaves
    verification = None
    if verify:
        from pcr_certify.certify.parallel import executor

        from .verify import VerifyError, verify_document

        try:
            with executor(workers) as ex:
                r = verify_document(m, ex)
            verification = f"verified: {r['leaves']} leaves, every claim re-proven at {r['precision']} bits"
        except VerifyError as exc:
            verification = f"REJECTED: {exc}"
    aspect = home_aspect(robot, leaves, root)
    zones = find_zones(robot, aspect, leaves, root, m.precision, ratios) if aspect is not None else {}
    return Analysis(plots.document(m), robot, root, leaves, volumes(leaves, root.volume()), aspect, zones,
                    check_claims(robot, leaves), verification)


def analysis_json(a: Analysis) -> dict:
    """The aspect and the zones as plain data (for the map's ``analysis`` section and --json)."""
    if a.aspect is None:
        return {"aspect": None, "zones": None}
    asp = a.aspect
    return {"aspect": {"mode": "home", "sign": asp.sign, "volume_fraction": float(asp.volume),
                       "volume": float(asp.volume * a.root.volume()), "bounds": [list(b) for b in asp.bounds],
                       "leaves": len(asp.leaves),
                       "undecided_touching_fraction": float(asp.undecided_touching),
                       "walls": {k: float(v) for k, v in sorted(asp.walls.items())}},
            "zones": {k: z.as_json() for k, z in a.zones.items()}}


def analysis_text(a: Analysis) -> str:
    """The aspect and the zones in a few lines (``run --aspect home``)."""
    if a.aspect is None:
        return "home aspect: none (the home mode is not proven regular at the home pose)"
    d = analysis_json(a)["aspect"]
    type2_only = bool(a.leaves) and not a.leaves[0].legs
    lines = [f"home aspect: {d['volume']:.6g} m^2 rad = {d['volume_fraction']:.2%} of X0 in {d['leaves']} leaves, "
             f"det J {'+' if d['sign'] > 0 else '-'}; undecided touching it {d['undecided_touching_fraction']:.2%}"
             + (" (a --type2-only map: det J's sign alone; type I singularities and reachability are not mapped)"
                if type2_only else ""),
             f"  bounding box x {d['bounds'][0]}, y {d['bounds'][1]}, phi {d['bounds'][2]}"]
    for name, z in a.zones.items():
        up = "no singularity proven in X0" if z.upper is None else f"singular pose proven within {z.upper:.6g}"
        lines.append(f"  {name:<11} free up to {z.lower:.6g}; {up}")
    return "\n".join(lines)


# -- the document -------------------------------------------------------------------

def _figures(a: Analysis, slices: int = 3):
    """(title, figure) of every picture of the report."""
    from . import plots

    phi0 = a.robot.home_pose[2]
    aspect = set(a.aspect.leaves) if a.aspect else None
    zone_data = {k: z.as_json() for k, z in a.zones.items()}
    out = [(f"Slice at the home orientation phi = {phi0:.4g} rad, the home aspect and the zones",
            plots.slice_figure(a.doc, phi0, aspect=aspect, zones=zone_data))]
    lo, hi = a.root.lo[2], a.root.hi[2]
    for t in range(1, slices + 1):
        phi = lo + (hi - lo) * t / (slices + 1)
        if phi != phi0:
            out.append((f"Slice at phi = {phi:.4g} rad", plots.slice_figure(a.doc, phi, aspect=aspect)))
    if a.leaves and a.leaves[0].legs:
        for leg in range(3):
            out.append((f"Posture count of leg {leg + 1} at phi = {phi0:.4g} rad",
                        plots.posture_count_figure(a.doc, leg, phi0)))
    out.append(("Singular and limit boxes in (x, y, phi)", plots.singular_boxes_3d(a.doc)))
    try:
        out.append(("The robot at home, with the lines of J's rows", plots.robot_figure(a.robot, a.robot.home_pose)))
    except ValueError as exc:            # the robot does not close at home: say so, draw the rest
        out.append((f"The robot at home cannot be drawn: {exc}", None))
    return out


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    return base64.b64encode(buf.getvalue()).decode()


def _table(rows, head=None) -> str:
    esc = lambda v: html.escape(str(v))  # noqa: E731
    out = ["<table>"]
    if head:
        out.append("<tr>" + "".join(f"<th>{esc(h)}</th>" for h in head) + "</tr>")
    out += ["<tr>" + "".join(f"<td>{esc(v)}</td>" for v in r) + "</tr>" for r in rows]
    return "\n".join(out + ["</table>"])


def _pct(v) -> str:
    return f"{float(v):.3%}"


def _sections(a: Analysis) -> list[tuple[str, str]]:
    """(heading, HTML body) of every text section."""
    doc, robot = a.doc, a.robot
    run = doc.get("run", {})
    settings = doc["engine"]["settings"]
    legs = doc["robot"]["legs"]
    keys = sorted({k for leg in legs for k in leg})
    sec = [("Robot", f"<p>{html.escape(robot.design_name)} {html.escape(robot.name)}; home pose "
                     f"{list(robot.home_pose)} (m, m, rad).</p>"
                     + _table([[k] + [leg.get(k, "") for leg in legs] for k in keys], ["parameter", "leg 1", "leg 2",
                                                                                         "leg 3"])),
           ("Run", _table([["X0", doc["X0"]], ["eps", doc["eps"]], ["engine", f"{doc['engine']['name']} "
                           f"{doc['engine']['version']} (engine {doc['engine']['engine']})"]]
                          + [[k, v] for k, v in settings.items()] + [[k, v] for k, v in run.items()])),
           ("Verification", f"<p class='{'bad' if a.verification and a.verification.startswith('REJ') else 'ok'}'>"
                            f"{html.escape(a.verification or 'not run')}</p>")]
    v = a.volumes
    rows = [[k, _pct(val)] for k, val in sorted(v["by_leaf"].items(), key=lambda kv: -kv[1])]
    mode_rows = [[("every mode" if label is None else list(label)),
                  ", ".join(f"{s} {_pct(x)}" for s, x in sorted(st.items()))]
                 for label, st in sorted(v["by_mode"].items(), key=lambda kv: str(kv[0]))]
    sec.append(("Volumes", "<p>Fractions of X0's volume; a leaf is 'regular' when every mode of it is.</p>"
                + _table(rows, ["leaves by their worst mode", "volume"])
                + "<p>Per mode label (a label names a posture only within a leaf):</p>"
                + _table(mode_rows, ["mode", "statuses"])))
    if a.aspect is None:
        sec.append(("Home aspect", "<p>The home mode is not regular at the home pose (or home is outside X0 / "
                                   "not reachable): no aspect.</p>"))
    else:
        data = analysis_json(a)["aspect"]
        walls = ", ".join(f"{k} {_pct(x)}" for k, x in data["walls"].items()) or "none"
        sec.append(("Home aspect", _table([
            ["certified volume", f"{data['volume']:.6g} m² rad ({_pct(data['volume_fraction'])} of X0)"],
            ["bounding box", data["bounds"]], ["leaves", data["leaves"]], ["sign of det J", f"{data['sign']:+d}"],
            ["undecided volume touching it (error bar)", _pct(data["undecided_touching_fraction"])],
            ["its neighbours across faces, by status", walls]])
            + ("<p><b>A --type2-only map:</b> the aspect follows det J's sign alone; type I singularities and "
               "reachability are not mapped, so it may hold poses the robot cannot reach.</p>"
               if not a.leaves[0].legs else
               "<p>Leaves are joined only across faces where each posture provably continues "
               "(same monotone root on the face).</p>")))
        zrows = []
        for name, z in a.zones.items():
            unit = {"disc": "m (radius)", "box": "(scale of the ratios)", "orientation": "rad"}[name]
            kind = {"type2": "type II: det J + and - at", "type1": "type I: a fold between"}.get(
                z.detail.get("upper_from"), "")
            zrows.append([name, f"{z.lower:.6g}", "none proven in X0" if z.upper is None else f"{z.upper:.6g}", unit,
                          "" if z.witness is None else f"{kind} " + "; ".join(str(list(p)) for p in z.witness)])
        sec.append(("Singularity-free zones about home", _table(zrows, ["zone", "proven free up to",
                                                                         "singularity proven within", "unit",
                                                                         "the singularity behind the upper bound"])
                    + "<p>Box ratios: " + html.escape(str(a.zones['box'].detail.get('ratios'))) + "; "
                    "orientation range: " + html.escape(str({k: a.zones['orientation'].detail[k] for k in (
                        'minus_lower', 'plus_lower', 'minus_upper', 'plus_upper')})) + ".</p>"))
    sec.append(("The paper's claims", _table([[c["claim"], c["paper"], c["verdict"], c["evidence"]]
                                              for c in a.claims], ["claim", "where", "verdict", "evidence"])))
    return sec


STYLE = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:3px 8px;font-size:90%;
vertical-align:top}th{background:#eee}.ok{color:#1a7f37;font-weight:bold}.bad{color:#b00;font-weight:bold}
img{max-width:100%}"""


def write_report(a: Analysis, out, pdf=None) -> None:
    """Write the HTML report to ``out`` (and a PDF to ``pdf``), atomically."""
    figures = _figures(a)
    body = [f"<h1>Design verification report: {html.escape(a.robot.design_name)} {html.escape(a.robot.name)}</h1>"]
    for head, text in _sections(a):
        body.append(f"<h2>{html.escape(head)}</h2>\n{text}")
    body.append("<h2>Pictures</h2>")
    for title, fig in figures:
        body.append(f"<h3>{html.escape(title)}</h3>")
        if fig is not None:
            body.append(f"<img alt='{html.escape(title)}' src='data:image/png;base64,{_png(fig)}'>")
    page = ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>pcr-certify report</title>"
            f"<style>{STYLE}</style></head><body>" + "\n".join(body) + "</body></html>\n")
    atomic_write(Path(out), lambda fh: fh.write(page.encode()))
    if pdf:
        _write_pdf(a, figures, pdf)


def _write_pdf(a: Analysis, figures, path) -> None:
    from matplotlib.backends.backend_pdf import PdfPages
    from matplotlib.figure import Figure

    def write(fh):
        with PdfPages(fh) as pages:
            for head, text in _sections(a):
                fig = Figure(figsize=(8.27, 11.69))
                plain = html.unescape(_strip_tags(text))
                fig.text(0.05, 0.95, head, fontsize=14, weight="bold", va="top")
                fig.text(0.05, 0.92, _wrap(plain), fontsize=7, va="top", family="monospace")
                pages.savefig(fig)
            for title, f in figures:
                if f is not None:
                    f.suptitle(title, fontsize=9)
                    pages.savefig(f)
    atomic_write(Path(path), write)


def _strip_tags(text: str) -> str:
    import re

    text = re.sub(r"</tr>", "\n", text)
    text = re.sub(r"</t[dh]>", "  |  ", text)
    text = re.sub(r"</p>", "\n", text)
    return re.sub(r"<[^>]+>", "", text)


def _wrap(text: str, width: int = 120) -> str:
    import textwrap

    return "\n".join(textwrap.fill(line, width) if line.strip() else "" for line in text.splitlines())
