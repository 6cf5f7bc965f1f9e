"""Design sweeps (``app/sweep.py``): the sweep file's refusals, and rows that do not depend on how they were run."""

from __future__ import annotations

import pytest
from pcr_certify.sweep import SweepError, load_sweep, run_sweep

from .helpers import EXAMPLES

SMALL_BOX = (("x = [-0.03, 0.03]", "x = [-0.01, 0.01]"), ("y = [-0.03, 0.03]", "y = [-0.01, 0.01]"),
             ("phi = [-0.3, 0.3]", "phi = [-0.1, 0.1]"))


def small_robot(tmp_path) -> object:
    """The 3-RFR example over a small workspace, as ``small.toml``."""
    text = (EXAMPLES / "3-RFR.toml").read_text()
    for old, new in SMALL_BOX:
        text = text.replace(old, new)
    path = tmp_path / "small.toml"
    path.write_text(text)
    return path


def small_sweep(tmp_path, sweep_lines: str) -> object:
    small_robot(tmp_path)
    path = tmp_path / "sweep.toml"
    path.write_text(f'[sweep]\nbase = "small.toml"\n{sweep_lines}\n[parameters]\nlink_length = [0.17, 0.18, 0.19]\n')
    return path


@pytest.mark.parametrize("line, key", [("scope = \"everything\"", "sweep.scope"), ("eps = 0", "sweep.eps"),
                                       ("workers = 0", "sweep.workers"), ("zone_ratios = [1, 2]", "sweep.zone_ratios"),
                                       ("zone_tol = 0", "sweep.zone_tol"), ("speed = 1", "speed")])
def test_a_bad_sweep_setting_is_refused_in_one_line_naming_the_file_and_key(tmp_path, line, key):
    path = small_sweep(tmp_path, line)
    with pytest.raises(SweepError) as info:
        load_sweep(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: {key}: expected")


def test_the_sweep_defaults_to_the_home_scope_at_one_thirty_second(tmp_path):
    _, opts = load_sweep(small_sweep(tmp_path, ""))
    assert opts["scope"] == "home" and opts["eps"] == 1 / 32


def _without_seconds(rows):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


@pytest.mark.parametrize("scope", ["home", "all"])
def test_the_rows_are_the_same_on_one_worker_and_on_two(tmp_path, scope):
    """Candidates side by side (home) or each on every worker (all): the same ranking and figures."""
    candidates, opts = load_sweep(small_sweep(tmp_path, "eps = 0.25"))
    one = run_sweep(candidates, opts["eps"], 1, scope=scope)
    two = run_sweep(candidates, opts["eps"], 2, scope=scope)
    assert _without_seconds(one) == _without_seconds(two)
    assert [r["rank"] for r in one] == [1, 2, 3] and {r["scope"] for r in one} == {scope}
    if scope == "home":
        # the home scope leaves other modes undecided on purpose: its undecided volume is the aspect's edge
        assert all(r["undecided_fraction"] == r["aspect_undecided_touching"] for r in one)


def test_a_single_candidate_gets_every_worker_and_the_same_row(tmp_path, monkeypatch):
    """One candidate of the home scope runs its home search on all the workers (not one of them, the
    others idle): the row is the one a single worker gives."""
    import pcr_certify.sweep as sweep

    path = tmp_path / "sweep.toml"
    path.write_text(f'[sweep]\nrobots = ["{small_robot(tmp_path)}"]\neps = 0.25\n')
    candidates, opts = load_sweep(path)
    asked = []
    certify = sweep.certify_robot

    def spy(*args, **kwargs):
        asked.append(kwargs["workers"])
        return certify(*args, **kwargs)

    monkeypatch.setattr(sweep, "certify_robot", spy)
    one = run_sweep(candidates, opts["eps"], 1)
    two = run_sweep(candidates, opts["eps"], 2)
    assert asked == [1, 2]
    assert _without_seconds(one) == _without_seconds(two)


def test_zones_to_a_tolerance_sharpen_the_grid_s_brackets(tmp_path):
    """With ``zone_tol`` each zone is bracketed to it, and both brackets hold the true size (both proven): each
    lower bound lies under the other's upper bound, and the tolerance's bracket is the narrower.

    3-RFR on the example's workspace at eps 1/4: the disc is a fold's (the legs' route), the orientation range
    a type II wall's (the map search), both within 1e-3 relative; the box zone need not have an upper bound.
    """
    path = tmp_path / "sweep.toml"
    robot = EXAMPLES / "3-RFR.toml"
    path.write_text(f'[sweep]\nrobots = ["{robot}"]\neps = 0.25\nzone_tol = 1e-3\n')
    candidates, opts = load_sweep(path)
    sharp, = run_sweep(candidates, opts["eps"], 1, zone_tol=opts["zone_tol"])
    grid, = run_sweep(candidates, opts["eps"], 1)
    assert sharp["zone_tol"] == 1e-3 and grid["zone_tol"] is None
    for kind, unit in (("disc", "_m"), ("orientation", "_rad")):
        lo, hi = sharp[f"{kind}_lower{unit}"], sharp[f"{kind}_upper{unit}"]
        assert hi is not None and lo <= hi <= lo * (1 + 1e-3)
        g_lo, g_hi = grid[f"{kind}_lower{unit}"], grid[f"{kind}_upper{unit}"]
        assert g_lo <= hi and (g_hi is None or (lo <= g_hi and hi - lo < g_hi - g_lo))
