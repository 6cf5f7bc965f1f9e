"""Every number a user can type is read; every bad input is one line on stderr, exit 2, before any work.

"Before any work": the library calls that do the work (certify_to_file, analyse, the plots,
the sweep) are replaced by ones that fail the test if reached.  Files written honour the umask.
"""

from __future__ import annotations

import json
import os
import re
import stat

import pytest
from pcr_certify import cli
from pcr_certify.certify.box import Box
from pcr_certify.jobs import certify_robot
from pcr_certify.regions.checkpoint import checkpoint_path
from pcr_certify.regions.mapfile import load_map, write_map

from tests.helpers import EXAMPLES, reference_robot

RFR = str(EXAMPLES / "3-RFR.toml")
TINY = ["--box", "-1e-2", "1e-2", "-1e-2", "1e-2", "-1/10", "1/10"]      # two leaves, a tenth of a second


@pytest.fixture(scope="module")
def tiny_map(tmp_path_factory):
    """The 3-RFR over +-10 mm, +-0.1 rad at eps 1/2: two regular leaves."""
    robot = reference_robot("RFR")
    box = Box((-0.01, -0.01, -0.1), (0.01, 0.01, 0.1))
    doc, _ = certify_robot(robot, box, tuple(w / 2 for w in box.widths))
    path = tmp_path_factory.mktemp("tiny") / "tiny.json"
    write_map(path, doc)
    return path


@pytest.fixture(scope="module")
def mixed_map(tmp_path_factory):
    """A map with regular, type I and undecided leaves, the last two on its home aspect's edge (a few seconds):
    3-RFP at eps (10 mm, 10 mm, 0.2 rad), 128 leaves at engine 17.  (The 3-RFR map it replaced, +-0.1 rad at
    eps (10 mm, 10 mm, 0.1 rad), has no undecided leaf on that edge since engine 17.)"""
    robot = reference_robot("RFP")
    root = Box((-0.03, -0.03, -0.2), (0.03, 0.03, 0.2))
    doc, _ = certify_robot(robot, root, (0.01, 0.01, 0.2))
    path = tmp_path_factory.mktemp("mixed") / "rfr.json"
    write_map(path, doc)
    return path


def run(capsys, *argv):
    capsys.readouterr()
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), f"expected one line on stderr, got {err!r}"
    return lines[0]


@pytest.fixture
def no_work(monkeypatch):
    """The work itself: reaching it fails the test (every check must come first)."""
    def forbidden(*args, **kwargs):
        raise AssertionError("the work started before the input was checked")

    import pcr_certify.jobs
    import pcr_certify.regions.plots
    import pcr_certify.regions.report
    import pcr_certify.sweep

    monkeypatch.setattr(pcr_certify.jobs, "certify_to_file", forbidden)
    monkeypatch.setattr(pcr_certify.regions.report, "analyse", forbidden)
    monkeypatch.setattr(pcr_certify.regions.report, "write_report", forbidden)
    monkeypatch.setattr(pcr_certify.sweep, "run_sweep", forbidden)
    for name in ("slice_figure", "posture_count_figure", "singular_boxes_3d", "robot_figure", "save"):
        monkeypatch.setattr(pcr_certify.regions.plots, name, forbidden)


# -- numbers as users type them ----------------------------------------------------------------

@pytest.mark.parametrize("pose", [["-1.3e-05", "0.01", "0.1"], ["-1.3E-05", "-.01", "-1e-1"], ["-1/100", "1_0e-3", "0"]])
def test_ik_accepts_every_way_of_writing_a_float(capsys, pose):
    code, out, err = run(capsys, "ik", RFR, "--pose", *pose, "--json")
    assert code == 0, err
    from fractions import Fraction

    expected = [float(Fraction(p.replace("_", ""))) if "/" in p else float(p) for p in pose]
    assert json.loads(out)["pose"] == expected


def test_query_reads_a_negative_exponent_pose_and_echoes_it(capsys, tiny_map):
    code, out, err = run(capsys, "query", tiny_map, "--pose", "-1.3e-05", "0.001", "-2e-2", "--json")
    assert code == 0, err
    assert json.loads(out)["pose"] == [-1.3e-05, 0.001, -0.02]


def test_run_reads_fractions_and_exponents_in_box_and_eps(capsys, tmp_path):
    out = tmp_path / "m.json"
    code, _, err = run(capsys, "run", RFR, *TINY, "--eps", "1/2", "--workers", "1", "--quiet", "--out", out)
    assert code == 0, err
    m = load_map(out)
    assert [list(pair) for pair in zip(m.root.lo, m.root.hi)] == [[-0.01, 0.01], [-0.01, 0.01], [-0.1, 0.1]]
    assert list(m.eps) == [0.01, 0.01, 0.1]                  # half of each width


# -- bad input: one line, exit 2, nothing done -------------------------------------------------

BAD_RUN = {
    "pose of ik not finite": ["ik", RFR, "--pose", "nan", "0", "0"],
    "ik pose infinite": ["ik", RFR, "--pose", "0", "-inf", "0"],
    "box infinite": ["run", RFR, "--box", "-1", "1", "-1", "1", "-1", "inf", "--out", "{tmp}/m.json"],
    "box nan": ["run", RFR, "--box", "nan", "1", "-1", "1", "-1", "1", "--out", "{tmp}/m.json"],
    "box upside down": ["run", RFR, "--box", "1e-2", "-1e-2", "-1", "1", "-1", "1", "--out", "{tmp}/m.json"],
    "eps nan": ["run", RFR, "--eps", "nan", "--out", "{tmp}/m.json"],
    "eps zero": ["run", RFR, "--eps", "0", "--out", "{tmp}/m.json"],
    "eps negative fraction": ["run", RFR, "--eps", "-1/8", "--out", "{tmp}/m.json"],
    "eps two numbers": ["run", RFR, "--eps", "1/8", "1/8", "--out", "{tmp}/m.json"],
    "eps not a number": ["run", RFR, "--eps", "fine", "--out", "{tmp}/m.json"],
    "time limit negative": ["run", RFR, "--time-limit", "-1", "--out", "{tmp}/m.json"],
    "time limit zero": ["run", RFR, "--time-limit", "0", "--out", "{tmp}/m.json"],
    "max boxes zero": ["run", RFR, "--max-boxes", "0", "--out", "{tmp}/m.json"],
    "checkpoint every zero": ["run", RFR, "--checkpoint-every", "0", "--out", "{tmp}/m.json"],
    "postures out of range": ["run", RFR, *TINY, "--postures", "0,0,9", "--out", "{tmp}/m.json"],
    "postures of two": ["run", RFR, "--postures", "0,0", "--out", "{tmp}/m.json"],
    "workers zero": ["run", RFR, "--workers", "0", "--out", "{tmp}/m.json"],
    "an unknown option": ["run", RFR, "--out", "{tmp}/m.json", "--fast"],
    "a missing option": ["run", RFR],
    "verify workers zero": ["verify", "{map}", "--workers", "0"],
    "query pose nan": ["query", "{map}", "--pose", "0", "nan", "0"],
    "query pose outside X0": ["query", "{map}", "--pose", "1", "1", "1"],
    "plot phi outside X0": ["plot", "{map}", "--phi", "3", "--out", "{tmp}/s.png"],
    "plot phi nan": ["plot", "{map}", "--phi", "nan", "--out", "{tmp}/s.png"],
    "plot mode the map lacks": ["plot", "{map}", "--mode", "9,9,9", "--out", "{tmp}/s.png"],
    "plot mode not a label": ["plot", "{map}", "--mode", "a,b,c", "--out", "{tmp}/s.png"],
    "plot robot pose nan": ["plot", "{map}", "robot", "--pose", "nan", "0", "0", "--out", "{tmp}/s.png"],
    "plot pdf": ["plot", "{map}", "--out", "{tmp}/s.pdf"],
    "sweep eps above one": ["sweep", str(EXAMPLES / "sweep-nine-designs.toml"), "--eps", "2", "--out", "{tmp}/t.csv"],
    "sweep workers zero": ["sweep", str(EXAMPLES / "sweep-nine-designs.toml"), "--workers", "0", "--out", "{tmp}/t.csv"],
    "export nothing asked": ["export", "{map}"],
}


@pytest.mark.parametrize("name", list(BAD_RUN))
def test_bad_input_is_one_line_and_exit_2_before_any_work(name, capsys, tmp_path, tiny_map, no_work):
    argv = [a.format(tmp=tmp_path, map=tiny_map) for a in BAD_RUN[name]]
    code, out, err = run(capsys, *argv)
    assert code == 2, (name, out, err)
    line = one_line(err)
    assert line.startswith("pcr-certify"), line
    assert "Traceback" not in err and out == ""
    assert not [p for p in tmp_path.iterdir() if p.name != "profile"]       # nothing written


def test_messages_name_the_option_and_what_was_expected(capsys, tmp_path, tiny_map):
    cases = [(["run", RFR, "--eps", "nan", "--out", tmp_path / "m.json"], ["--eps", "finite"]),
             (["run", RFR, "--eps", "1/8", "1/8", "--out", tmp_path / "m.json"], ["--eps", "one positive fraction",
                                                                                 "three positive widths"]),
             (["run", RFR, "--time-limit", "-1", "--out", tmp_path / "m.json"], ["--time-limit", "positive"]),
             (["run", RFR, *TINY, "--postures", "0,0,9", "--out", tmp_path / "m.json"], ["--postures 0,0,9", "leg 3",
                                                                                        "indices 0 to 1"]),
             (["plot", tiny_map, "--phi", "3", "--out", tmp_path / "s.png"], ["--phi", "-0.1 to 0.1 rad"]),
             (["plot", tiny_map, "--mode", "9,9,9", "--out", tmp_path / "s.png"], ["--mode 9,9,9", "1,1,1"])]
    for argv, words in cases:
        _, _, err = run(capsys, *argv)
        for w in words:
            assert w in err, (argv, err)


def test_the_help_says_what_one_and_three_eps_numbers_mean(capsys):
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "one number is a fraction of X0's width on every axis" in text and "1/8" in text
    assert "three numbers EX EY EPHI are absolute widths in m, m, rad" in text


# -- output paths ---------------------------------------------------------------------------------

def bad_paths(tmp_path):
    (tmp_path / "a-folder").mkdir()
    return {"in /proc": "/proc/x{suffix}", "in a missing folder": str(tmp_path / "missing" / "x{suffix}"),
            "a folder": str(tmp_path / "a-folder"), "a device": "/dev/null"}


OUTPUTS = {   # command (with {out} where the path goes), the suffix it wants
    "run --out": (["run", RFR, *TINY, "--eps", "1/2", "--out", "{out}"], ".json"),
    "run --npz": (["run", RFR, *TINY, "--eps", "1/2", "--out", "{tmp}/m.json", "--npz", "{out}"], ".npz"),
    "report --out": (["report", "{map}", "--out", "{out}"], ".html"),
    "report --pdf": (["report", "{map}", "--out", "{tmp}/r.html", "--pdf", "{out}"], ".pdf"),
    "plot --out": (["plot", "{map}", "--out", "{out}"], ".png"),
    "sweep --out": (["sweep", str(EXAMPLES / "sweep-nine-designs.toml"), "--out", "{out}"], ".csv"),
    "sweep --plot": (["sweep", str(EXAMPLES / "sweep-nine-designs.toml"), "--out", "{tmp}/t.csv", "--plot", "{out}"],
                     ".png"),
    "export --csv": (["export", "{map}", "--csv", "{out}"], ".csv"),
    "export --vtu": (["export", "{map}", "--vtu", "{out}"], ".vtu"),
    "export --zones": (["export", "{map}", "--zones", "{out}"], ".json"),
}


@pytest.mark.parametrize("where", ["in /proc", "in a missing folder", "a folder", "a device"])
@pytest.mark.parametrize("option", list(OUTPUTS))
def test_unwritable_outputs_are_refused_before_the_work(option, where, capsys, tmp_path, tiny_map, no_work):
    argv, suffix = OUTPUTS[option]
    target = bad_paths(tmp_path)[where].format(suffix=suffix)
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = run(capsys, *[a.format(out=target, tmp=tmp_path, map=tiny_map) for a in argv])
    assert code == 2, (option, where, out, err)
    line = one_line(err)
    assert option.split()[1] in line and target in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == before           # nothing written, no checkpoint
    assert os.path.exists("/dev/null") and stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_an_output_may_not_overwrite_the_input(capsys, tmp_path, tiny_map, no_work):
    for argv in (["report", tiny_map, "--out", tiny_map.with_suffix(".html"), "--pdf", tiny_map.with_suffix(".html")],
                 ["run", RFR, "--out", RFR]):
        code, _, err = run(capsys, *argv)
        assert code == 2 and "expected a" in one_line(err)


# -- resuming ------------------------------------------------------------------------------------

def test_resume_without_a_checkpoint_says_so_in_one_line_and_runs(capsys, tmp_path):
    out = tmp_path / "m.json"
    code, stdout, err = run(capsys, "run", RFR, *TINY, "--eps", "1/2", "--workers", "1", "--quiet", "--out", out,
                            "--resume")
    assert code == 0 and out.exists()
    line = one_line(err)
    assert "--resume" in line and "no checkpoint" in line and "starting from the beginning" in line
    assert "map written to" in stdout


def test_resume_says_what_it_reuses_and_a_checkpoint_is_never_overwritten_silently(capsys, tmp_path):
    out = tmp_path / "m.json"
    robot = reference_robot("RFR")
    box = Box((-0.03, -0.03, -0.3), (0.03, 0.03, 0.3))            # big enough to be cut into subtrees

    def interrupt(run):                 # Ctrl-C after the first finished subtree: the checkpoint is written
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        certify_robot(robot, box, tuple(w / 8 for w in box.widths), checkpoint=checkpoint_path(out),
                      progress=interrupt)
    assert checkpoint_path(out).exists()
    argv = ["run", RFR, "--box", "-0.03", "0.03", "-0.03", "0.03", "-0.3", "0.3", "--eps", "1/8", "--workers", "1",
            "--quiet", "--out", out]
    code, _, err = run(capsys, *argv)                 # a checkpoint exists and --resume was not asked
    assert code == 2 and "--resume" in one_line(err) and checkpoint_path(out).exists()
    code, _, err = run(capsys, *argv, "--resume")
    assert code == 0, err
    line = one_line(err)
    assert re.match(rf"pcr-certify: resuming from {re.escape(str(checkpoint_path(out)))}: [1-9]\d* of [1-9]\d* "
                    r"subtrees done \(\d+\.\d% of X0, \d+ boxes reused\)$", line), line


# -- query's exit status ----------------------------------------------------------------------------

def test_query_exit_status_is_the_answer(capsys, mixed_map):
    from pcr_certify.regions.aspect import home_aspect
    from pcr_certify.regions.mapfile import load_map

    m = load_map(mixed_map)
    aspect = home_aspect(m.robot, m.leaves, m.root)
    walls = {n: status for n, _, status in aspect.boundary}
    inside = next(n for n in aspect.leaves)
    proven_out = next(n for n, s in walls.items() if s == "type1")
    unsure = next((n for n, s in walls.items() if s == "undecided"), None)
    for n, code_wanted, in_aspect in [(inside, 0, True), (proven_out, 3, False)] + \
            ([(unsure, 4, False)] if unsure is not None else []):
        b = m.leaves[n].box
        # a pose well inside that leaf only (off every face)
        pose = [lo + 0.37 * (hi - lo) for lo, hi in zip(b.lo, b.hi)]
        code, out, _ = run(capsys, "query", mixed_map, "--pose", *map(repr, pose), "--json")
        answer = json.loads(out)
        assert code == code_wanted == answer["exit_status"] and answer["in_home_aspect"] is in_aspect
        assert answer["pose"] == pose and answer["leaf_index"] == n
        assert (answer["home_mode"] is not None) is in_aspect
        code, text, _ = run(capsys, "query", mixed_map, "--pose", *map(repr, pose))
        assert code == code_wanted and text.startswith("pose x = ")
        assert text.splitlines()[1].strip().startswith("in the home aspect") is in_aspect
    assert unsure is not None, "the map should border its aspect with undecided leaves (otherwise exit 4 is untested)"


# -- files and the umask ---------------------------------------------------------------------------

@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_files_written_honour_the_umask(capsys, tmp_path, umask):
    previous = os.umask(umask)
    try:
        m, r = tmp_path / "m.json", tmp_path / "r.html"
        assert run(capsys, "run", RFR, *TINY, "--eps", "1/2", "--workers", "1", "--quiet", "--out", m,
                   "--npz", tmp_path / "m.npz")[0] == 0
        assert run(capsys, "report", m, "--no-verify", "--quiet", "--out", r, "--pdf", tmp_path / "r.pdf")[0] == 0
        assert run(capsys, "plot", m, "--out", tmp_path / "s.svg")[0] == 0
        assert run(capsys, "export", m, "--csv", tmp_path / "l.csv", "--zones", tmp_path / "z.json")[0] == 0
    finally:
        os.umask(previous)
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == ["l.csv", "m.json", "m.npz", "r.html", "r.pdf", "s.svg", "z.json"]
    for p in tmp_path.iterdir():
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask, p.name


# -- progress on a terminal --------------------------------------------------------------------------

class _Terminal:
    def __init__(self):
        self.text = ""

    def write(self, s):
        self.text += s

    def flush(self):
        pass

    def isatty(self):
        return True


def test_the_run_bar_has_no_stray_comma_and_is_silent_off_a_terminal():
    from pcr_certify.progress import leaf_bar, progress_bar

    class Work:                                    # what the engine's progress record offers
        boxes, done, total = 8, 1, 2

        def volume_done(self):
            return 0.5

    term = _Terminal()
    with progress_bar(stream=term, label="3-RFR") as progress:
        progress(Work())
    last = term.text.replace("\r", "\n").strip().splitlines()[-1]
    assert "50%" in last and "| 1/2 subtrees, 8 boxes [" in last and "|," not in last and ", ," not in last
    quiet = _Terminal()
    quiet.isatty = lambda: False
    with progress_bar(stream=quiet) as progress, leaf_bar(3, "verifying", stream=quiet) as bar:
        assert progress is None and bar is None
    assert quiet.text == ""
