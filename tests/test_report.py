"""The design verification report: what its first screen says, in a real browser and in the PDF.

The HTML report is rendered by headless Chromium (Debian's ``chromium``; ``.ci/run`` installs
it) with a probe script added to a copy of it, which records where the verdict and the zones
table sit on a 1280 x 800 window and what they say; the PDF's first page is read with
poppler's ``pdftotext``.  Expected numbers come from ``regions.zones`` (the proofs), converted to
mm and degrees here, never from the report's own formatting.
"""

from __future__ import annotations

import hashlib
import html
import json
import math
import re
import shutil
import subprocess
from dataclasses import replace
from html.parser import HTMLParser
from types import SimpleNamespace

import pytest
from pcr_certify.certify.box import Box
from pcr_certify.jobs import certify_robot
from pcr_certify.regions.mapfile import load_map, write_map
from pcr_certify.regions.report import (
    Verification,
    analyse,
    analysis_text,
    render_html,
    report_blocks,
    report_figures,
    write_report,
    zone_limits,
)

from tests.helpers import reference_robot

BROWSER_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """A small real 3-RFR map (81 leaves), its analysis verified and not, and both reports written once."""
    folder = tmp_path_factory.mktemp("report")
    robot = reference_robot("RFR")
    root = Box((-0.03, -0.03, -0.1), (0.03, 0.03, 0.1))
    doc, _ = certify_robot(robot, root, (0.01, 0.01, 0.1))
    path = folder / "rfr.json"
    write_map(path, doc)
    m = load_map(path)
    verified = analyse(m, verify=True, command="pcr-certify report rfr.json --out verified.html")
    unverified = replace(verified, verification=Verification(None),
                         command="pcr-certify report rfr.json --no-verify --out unverified.html")
    figures = report_figures(verified)
    write_report(verified, folder / "verified.html", folder / "verified.pdf", figures=figures)
    write_report(unverified, folder / "unverified.html", figures=figures)
    return SimpleNamespace(folder=folder, path=path, map=m, verified=verified, unverified=unverified)


@pytest.fixture(scope="module")
def seen(reports, tmp_path_factory):
    """What the browser shows of both reports (one screenshot of each beside them, to look at)."""
    folder = tmp_path_factory.mktemp("browser")
    return {name: in_browser(reports.folder / f"{name}.html", folder) for name in ("verified", "unverified")}


# -- the browser -----------------------------------------------------------------------------

PROBE = """<script>window.addEventListener('load', function () { setTimeout(function () {
  function at(q) { var e = document.querySelector(q); if (!e) return null; var b = e.getBoundingClientRect();
    return {top: b.top, bottom: b.bottom, left: b.left, right: b.right, text: e.textContent, cls: e.className,
            background: getComputedStyle(e).backgroundColor, visible: b.width > 0 && b.height > 0}; }
  var c = document.getElementById('view3d'), painted = 0;
  if (c) { var d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
           for (var i = 3; i < d.length; i += 4) if (d[i] > 0) painted++; }
  var out = {height: innerHeight, width: innerWidth, verdict: at('#verdict'), zones: at('table.zones'),
             drawn: c && +c.getAttribute('data-drawn'), painted: painted,
             loaded: performance.getEntriesByType('resource').map(function (e) { return e.name; })};
  var p = document.createElement('pre'); p.id = 'probe'; p.textContent = JSON.stringify(out);
  document.body.appendChild(p); }, 300); });</script>"""


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        exe = shutil.which(name)
        if exe:
            return exe
    pytest.skip("headless Chromium not found: install Debian's 'chromium' (.ci/run does so where it can)")


def browser(args, profile, timeout=120) -> str:
    """Run headless Chromium once, in a fresh profile and a process group of its own, and return its stdout.

    The whole group is ended afterwards, so no helper process outlives the call (or holds the profile).
    """
    import os
    import signal

    proc = subprocess.Popen([chromium(), *BROWSER_FLAGS, f"--user-data-dir={profile}", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        out = ""
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
    return out


def in_browser(report, tmp_path, width=1280, height=800) -> dict:
    """What the probe saw of ``report`` on a window of that size (and a screenshot beside it, to look at)."""
    page = tmp_path / f"probe-{report.name}"
    page.write_text(report.read_text(encoding="utf-8").replace("</body>", PROBE + "</body>"), encoding="utf-8")
    window = [f"--window-size={width},{height}", "--virtual-time-budget=15000"]
    dom = browser([*window, "--dump-dom", page.as_uri()], tmp_path / f"profile-{report.stem}-dom")
    found = re.search(r'<pre id="probe">(.*?)</pre>', dom, re.S)
    assert found, "the probe did not run: " + dom[-500:]
    browser([*window, f"--screenshot={tmp_path / (report.stem + '.png')}", report.as_uri()],
            tmp_path / f"profile-{report.stem}-shot", timeout=60)
    return json.loads(html.unescape(found.group(1)))


def zone_numbers(text: str) -> dict:
    """The zone bounds as the first screen prints them (mm, degrees)."""
    def grab(pattern):
        hit = re.search(pattern, text)
        assert hit, f"{pattern!r} not in {text!r}"
        return [float(g.replace("\u2212", "-")) for g in hit.groups()]
    return {"disc": grab(r"radius ≥ ([\d.]+) mm \(([\d.e-]+) m\)"),
            "box": grab(r"±([\d.]+) mm × ±([\d.]+) mm × ±([\d.]+)°"),
            "orientation": grab(r"-([\d.]+)° \.\.\. \+([\d.]+)°")}


def shown_down(shown: float, proven: float) -> bool:
    """A proven lower bound printed to 4 significant digits, rounded down: never above it, within one digit."""
    return shown <= proven and proven - shown <= 1e-3 * proven + 1e-12


def check_zones_text(text: str, a) -> None:
    got = zone_numbers(text)
    disc, box, orientation = a.zones["disc"], a.zones["box"], a.zones["orientation"]
    assert shown_down(got["disc"][0], disc.lower * 1e3) and got["disc"][1] == disc.lower   # mm, and the exact m
    hx, hy, hphi = box.detail["half_widths_lower"]
    assert shown_down(got["box"][0], hx * 1e3) and shown_down(got["box"][1], hy * 1e3)
    assert shown_down(got["box"][2], math.degrees(hphi))
    assert shown_down(got["orientation"][0], math.degrees(orientation.detail["minus_lower"]))
    assert shown_down(got["orientation"][1], math.degrees(orientation.detail["plus_lower"]))


def test_the_first_screen_holds_the_verdict_and_the_zones_in_mm_and_degrees(reports, seen):
    seen = seen["verified"]
    assert seen["width"] == 1280
    verdict, zones = seen["verdict"], seen["zones"]
    assert verdict["visible"] and zones["visible"]
    assert verdict["bottom"] <= seen["height"] and zones["bottom"] <= seen["height"], "below the first screen"
    assert "Map verified" in verdict["text"] and "ok" in verdict["cls"].split()
    assert "mm" in zones["text"] and "°" in zones["text"]
    check_zones_text(zones["text"], reports.verified)
    assert "type I of leg" in zones["text"]                  # what limits the zones, in the designer's words
    assert seen["loaded"] == []                              # nothing fetched: no network, no CDN
    assert seen["drawn"] > 0 and seen["painted"] > 1000      # the 3-D view drew its boxes


def test_not_verified_does_not_look_like_a_pass(seen):
    ok, not_run = seen["verified"]["verdict"], seen["unverified"]["verdict"]
    assert "NOT verified" in not_run["text"] and "warn" in not_run["cls"].split() and "ok" not in not_run["cls"].split()
    assert not_run["background"] != ok["background"]
    assert "pcr-certify verify" in not_run["text"]           # and it says what to do


def test_a_rejected_map_says_so_on_the_first_screen(reports):
    # (that the checker rejects a tampered map, and report exits 1 on it, is tests/test_analysis.py's)
    a = replace(reports.verified, verification=Verification("rejected", "REJECTED: leaves[3]: a claim fails"))
    page = render_html(a, report_blocks(a, figures=[]))
    banner = re.search(r"<div class='banner (\w+)' id='verdict'><b class='title'>([^<]*)</b>(.*?)</div>", page)
    assert banner.group(1) == "bad" and "REJECTED" in banner.group(2) and "leaves[3]" in banner.group(3)


# -- the PDF -----------------------------------------------------------------------------------

def pdf_text(path, first=1, last=1) -> str:
    exe = shutil.which("pdftotext")
    if exe is None:
        pytest.skip("pdftotext not found: install Debian's 'poppler-utils' (.ci/run does so where it can)")
    return subprocess.run([exe, "-f", str(first), "-l", str(last), "-raw", str(path), "-"], capture_output=True,
                          text=True, check=True).stdout


def test_the_pdf_is_a_titled_document_with_the_same_first_page(reports):
    pdf = reports.folder / "verified.pdf"
    assert pdf.read_bytes().startswith(b"%PDF")
    first = pdf_text(pdf)
    assert "Design verification report: 3-RFR" in first and "Map verified" in first
    assert "Singularity-free zones about home" in first
    check_zones_text(" ".join(first.split()), reports.verified)     # in drawing order; cells wrap lines: join them
    info = subprocess.run([shutil.which("pdfinfo") or "pdfinfo", str(pdf)], capture_output=True, text=True).stdout
    assert "Title:" in info and "Design verification report: 3-RFR" in info
    pages = int(re.search(r"Pages:\s+(\d+)", info).group(1))
    assert pages >= 4                                              # first page, tables, pictures
    rest = pdf_text(pdf, 2, pages)
    assert "The paper's claims" in rest and "Provenance" in rest and reports.verified.sha256 in " ".join(rest.split())


# -- the text ----------------------------------------------------------------------------------

class _Text(HTMLParser):
    def __init__(self):
        super().__init__()
        self.parts, self._skip = [], 0

    def handle_starttag(self, tag, attrs):
        self._skip += tag in ("script", "style")

    def handle_endtag(self, tag):
        self._skip -= tag in ("script", "style")

    def handle_data(self, data):
        if not self._skip:
            self.parts.append(data)


def visible_text(page: str) -> str:
    p = _Text()
    p.feed(page)
    return " ".join(p.parts)


def test_no_python_reprs_and_no_network_references(reports):
    page = (reports.folder / "verified.html").read_text(encoding="utf-8")
    text = visible_text(page)
    for token in (r"\bNone\b", r"\bTrue\b", r"\bFalse\b", r"\['", r"\{'", r"Fraction\("):
        assert not re.search(token, text), token
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page)
    assert "@import" not in page and "url(http" not in page


def test_provenance_date_command_line_checksum_and_versions(reports):
    a = reports.verified
    text = visible_text((reports.folder / "verified.html").read_text(encoding="utf-8"))
    assert hashlib.sha256(reports.path.read_bytes()).hexdigest() == a.sha256 and a.sha256 in text
    assert "pcr-certify report rfr.json --out verified.html" in text
    assert re.search(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00", text)
    assert f"engine {reports.map.engine['engine']}" in text


def test_the_robots_parameters_and_home_mode_are_on_the_first_screen(reports):
    blocks = report_blocks(reports.verified, figures=[], viewer=False)
    first = render_html(reports.verified, blocks[:next(i for i, b in enumerate(blocks) if type(b).__name__ == "PageBreak")])
    text = visible_text(first)
    assert "base points at radius 200 mm" in text and "platform points at radius 50 mm, twisted by 10°" in text
    assert "link length l = 180 mm" in text and "no tolerances" in text
    assert re.search(r"mode \[\d, \d, \d\]", text) and "det J > 0 at home" in text
    assert "undecided" in text and "of X0" in text                     # the error bar


def test_the_report_lists_any_aspects_and_claims_it_is_given(reports):
    """Another analysis may add aspects (any object with volume, sign, bounds, leaves, a pose) and claims."""
    a = reports.verified
    extra = SimpleNamespace(name="mode [0, 0, 0], det J < 0", volume=a.aspect.volume / 3, sign=-1,
                            bounds=((-0.01, 0.0), (-0.02, 0.0), (-0.1, 0.0)), leaves={0: (0, 0, 0), 1: (0, 0, 0)},
                            pose=(-0.005, -0.01, -0.05), mode=(0, 0, 0))
    claim = {"claim": "an invented claim", "paper": "Sec. 9.9", "verdict": "contradicted", "evidence": "leaf 'abc'"}
    b = SimpleNamespace(**{k: getattr(a, k) for k in a.__dataclass_fields__})
    b = type(a)(**{**vars(b), "aspects": [a.aspect, extra], "claims": [*a.claims, claim]})
    text = visible_text(render_html(b, report_blocks(b, figures=[], viewer=False)))
    assert "mode [0, 0, 0], det J < 0" in text and "-5 mm, -10 mm, -2.865°" in text
    assert "an invented claim" in text and "Sec. 9.9" in text


def test_what_limits_each_zone_is_what_stands_at_its_bound(reports):
    """The disc's named blocker sits at the proven radius: a fold of that leg, or the edge of X0."""
    a = reports.verified
    limits = zone_limits(a)
    disc = a.zones["disc"]
    x0, y0, phi0 = a.robot.home_pose
    named = limits["disc"]
    assert named
    for words in named:
        if words.startswith("type I of leg"):
            legs = [int(v) for v in words[len("type I of leg "):].split(", ")]
            near = [lf for n, lf in enumerate(a.map.leaves) if n not in a.aspect.leaves
                    and lf.box.lo[2] <= phi0 <= lf.box.hi[2]
                    and abs(math.hypot(max(0, lf.box.lo[0] - x0, x0 - lf.box.hi[0]),
                                       max(0, lf.box.lo[1] - y0, y0 - lf.box.hi[1])) - disc.lower) <= 1e-12]
            assert any(c.kind == "fold" for lf in near for i in legs for c in lf.legs[i - 1]), words
        else:
            assert words == "the edge of the mapped box X0"
            r = a.map.root
            assert min(x0 - r.lo[0], r.hi[0] - x0, y0 - r.lo[1], r.hi[1] - y0) == pytest.approx(disc.lower, rel=1e-12)
    assert all(w.startswith(("below: ", "above: ")) for w in limits["orientation"])


def test_a_map_without_a_home_aspect_says_there_is_no_zone(tmp_path):
    robot = reference_robot("RFR")
    root = Box((0.02, 0.02, 0.05), (0.03, 0.03, 0.1))        # home (0, 0, 0) is outside
    doc, _ = certify_robot(robot, root, tuple(w / 2 for w in root.widths))
    write_map(tmp_path / "away.json", doc)
    a = analyse(load_map(tmp_path / "away.json"), verify=False)
    assert a.aspect is None and a.zones == {}
    text = visible_text(render_html(a, report_blocks(a, figures=[])))
    assert "proves no singularity-free zone about home" in text and "NOT verified" in text


@pytest.mark.parametrize("signs, contradicts", [((1, -1), True), ((1, 1), False)])
def test_a_map_whose_regular_leaves_change_sign_across_a_face_is_reported_rejected_not_crashed(signs, contradicts):
    """Two regular leaves of a det-J-only map share a face; det J cannot vanish there, so opposite signs are
    a false map (which only a corrupted file holds).  Unverified, its analysis says it contradicts itself
    (status rejected, no aspect, zones or claims drawn from it) instead of raising; of one sign, it is the
    one aspect of both leaves, and nothing is rejected."""
    from tests.test_plots import leaf, mode, synthetic_map

    m = synthetic_map([leaf(((0.0, 0.5), (0.0, 1.0), (-1.0, 1.0)), [mode(None, "regular", signs[0])], legs=[]),
                       leaf(((0.5, 1.0), (0.0, 1.0), (-1.0, 1.0)), [mode(None, "regular", signs[1])], legs=[])],
                      type2_only=True, home=(0.25, 0.5, 0.0))
    a = analyse(m, verify=False)
    if contradicts:
        assert a.rejected and a.verification.status is None     # the checker did not run: it is not said to
        assert "the map contradicts itself: det J changes sign" in a.verdict()
        assert a.aspect is None and a.zones == {} and a.claims == []
        # what a designer reads says why, not that home is merely not proven regular
        page = html.unescape(render_html(a, report_blocks(a)))
        assert "Map REJECTED: its own claims contradict each other" in page and "Not drawn." in page
        assert "Map NOT verified: the independent checker was not run" in page
        assert "Not checked." in page and "not proven regular at the home pose" not in page
        assert analysis_text(a).startswith("home aspect: not drawn (the map contradicts itself: ")
    else:
        assert not a.rejected and a.aspect is not None and len(a.aspect.leaves) == 2


def test_a_det_j_only_map_with_a_type1_leaf_is_analysed_without_fold_walls():
    """A det-J-only map follows no postures, so the zones' fold walls (which follow them) have nothing to
    follow: a type1 leaf next to its home aspect (a false claim there, which the verifier rejects) leaves the
    analysis with the aspect of the regular leaf, instead of failing on the legs it does not have."""
    from tests.test_plots import leaf, mode, synthetic_map

    m = synthetic_map([leaf(((0.0, 0.5), (0.0, 1.0), (-1.0, 1.0)), [mode(None, "regular", 1)], legs=[]),
                       leaf(((0.5, 1.0), (0.0, 1.0), (-1.0, 1.0)), [mode(None, "type1")], legs=[])],
                      type2_only=True, home=(0.25, 0.5, 0.0))
    a = analyse(m, verify=False)
    assert a.aspect is not None and len(a.aspect.leaves) == 1 and a.verification.status is None
