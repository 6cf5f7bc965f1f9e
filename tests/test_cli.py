"""The command line: designs, derive and ik --json on every example; the README's commands and field tables."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pcr_certify.cli import main
from pcr_certify.symbolic.designs import DESIGNS
from pcr_certify.symbolic.numeric import NUMPY, leg_function

from tests.helpers import EXAMPLES, reference_robot


def test_designs_lists_twelve_legs_marks_three_names_nine(capsys):
    assert main(["designs"]) == 0
    out = capsys.readouterr().out
    rejected = [line for line in out.splitlines() if "rejected" in line]
    assert sorted(line.split()[0] for line in rejected) == ["FPP", "PFP", "PPF"]
    for word in DESIGNS:
        assert f"3-{word}" in out


@pytest.mark.parametrize("word", ["FRR", "RPF"])
def test_derive_prints_closure_row_entry_and_det(word, capsys):
    assert main(["derive", f"3-{word}"]) == 0
    out = capsys.readouterr().out
    for needle in ("g = ", "J_i1 = ", "J_i3 = ", "k_i = ", "det J"):
        assert needle in out


def test_derive_unknown_design_is_a_one_line_error(capsys):
    assert main(["derive", "3-PPF"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.parametrize("word", list(DESIGNS))
def test_ik_json_at_home(word, capsys):
    robot = reference_robot(word)
    assert main(["ik", str(EXAMPLES / f"3-{word}.toml"), "--pose", "0", "0", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["design"] == f"3-{word}" and out["pose"] == [0.0, 0.0, 0.0]
    assert len(out["legs"]) == 3 and all(len(leg) >= 1 for leg in out["legs"])
    sizes = [len(leg) for leg in out["legs"]]
    assert len(out["modes"]) == sizes[0] * sizes[1] * sizes[2]
    for _i, (leg, postures) in enumerate(zip(robot.legs, out["legs"])):
        kappas = [p["kappa"] for p in postures]
        assert kappas == sorted(kappas)
        for p in postures:
            # k_i is K's entry at that posture: -c dg/dkappa of the closure
            _, _, _, _, gk = leg_function(word, "closure_gradient")(NUMPY, 0.0, 0.0, 0.0, p["kappa"],
                                                                     *leg.parameters())
            c = 0.5 if word in ("RFR", "FRR", "RRF") else 1.0
            assert p["k_i"] == pytest.approx(-c * gk, rel=1e-12, abs=1e-300)
            assert "k" not in p                      # one name per thing: kappa the curvature, k_i K's entry
            # the row is c * dg/d(x, y, phi): check it by central differences of the closure
            h = 1e-6
            for axis in range(3):
                plus, minus = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
                plus[axis], minus[axis] = h, -h
                g = leg_function(word, "closure")
                fd = (g(NUMPY, *plus, p["kappa"], *leg.parameters()) - g(NUMPY, *minus, p["kappa"], *leg.parameters())) / (2 * h)
                assert p["J_row"][axis] == pytest.approx(c * fd, rel=1e-6, abs=1e-9)
    for mode in out["modes"]:
        rows = [out["legs"][i][j]["J_row"] for i, j in enumerate(mode["postures"])]
        assert mode["det_J"] == pytest.approx(float(np.linalg.det(np.array(rows))), rel=1e-9, abs=1e-15)


def test_ik_human_readable(capsys):
    assert main(["ik", str(EXAMPLES / "3-RFR.toml"), "--pose", "0", "0", "0"]) == 0
    out = capsys.readouterr().out
    assert "leg 1: 2 posture(s)" in out and "working modes (8)" in out



# -- the README says what the tool does ----------------------------------------------------------

import re  # noqa: E402

from tests.helpers import ROOT  # noqa: E402

README = (ROOT / "README.md").read_text(encoding="utf-8")


def readme_section(title: str, level: str = "##") -> str:
    start = README.index(f"{level} {title}\n")
    rest = README[start + len(title) + len(level) + 2:]
    end = re.search(rf"^{level} ", rest, re.M)
    return rest[: end.start()] if end else rest


def documented_commands() -> dict[str, set[str]]:
    """Each command of the README's list, with the options its synopsis names."""
    out = {}
    for item in re.findall(r"^- `pcr-certify ([a-z]+)(.*?)`:", readme_section("Commands"), re.M | re.S):
        name, synopsis = item
        out[name] = set(re.findall(r"--[a-z0-9][a-z0-9-]*", synopsis))
    return out


def parser_commands() -> dict[str, set[str]]:
    import argparse

    from pcr_certify.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {name: {o for action in p._actions for o in action.option_strings if o.startswith("--") and o != "--help"}
            for name, p in sub.choices.items()}


def test_the_readme_lists_every_command_with_every_option():
    assert documented_commands() == parser_commands()


def test_the_readme_status_table_names_every_status_and_no_working_mode():
    from pcr_certify.certify.data import NO_MODE, Status

    rows = re.findall(r"^\| `([a-z0-9 ]+)` \|", readme_section("What a map says", "###"), re.M)
    assert set(rows) == {str(s) for s in Status} | {NO_MODE}


def field_tables() -> dict[str, list[str]]:
    """'ik --json' -> the field paths its table documents."""
    tables = {}
    for head, rest, body in re.findall(r"^#### `([^`]+)`([^\n(]*)[^\n]*\n(.*?)(?=^#### |^### |^## |\Z)", README,
                                       re.M | re.S):
        rest = rest.rstrip()
        paths = []
        for row in re.findall(r"^\| (.+?) \| .* \|$", body, re.M):
            if row.strip() in ("field", "---"):
                continue
            paths += re.findall(r"`([^`]+)`", row)
        tables[(head + rest).split(" (")[0]] = paths
    return tables


def flatten(value, prefix="") -> set[str]:
    """The field paths of a JSON value: a.b for keys, a[] for every element of a list holding objects."""
    def holds_objects(v):
        return isinstance(v, dict) or (isinstance(v, list) and any(holds_objects(x) for x in v))

    if isinstance(value, dict):
        out = set()
        for k, v in value.items():
            out |= flatten(v, f"{prefix}.{k}" if prefix else k)
        return out or {prefix}
    if isinstance(value, list) and holds_objects(value):
        out = set()
        for v in value:
            if holds_objects(v) or isinstance(v, list):
                out |= flatten(v, prefix + "[]")
        return out
    return {prefix}


def matches(pattern: str, path: str, prefix: bool = False) -> bool:
    regex = re.escape(pattern).replace(r"\*", r"[^.\[\]]+")
    return re.fullmatch(regex + (r"(\..*|\[\].*)?" if prefix else ""), path) is not None


def check_fields(table: str, outputs: list) -> None:
    documented = field_tables()[table]
    printed = set().union(*(flatten(o) for o in outputs))
    undocumented = sorted(p for p in printed if not any(matches(d, p) or matches(d, p + "[]") for d in documented))
    assert not undocumented, f"{table}: printed but not in the README's table: {undocumented}"
    unseen = [d for d in documented if not any(matches(d, p, prefix=True) for p in printed)]
    assert not unseen, f"{table}: in the README's table but never printed: {unseen}"


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    """A two-leaf 3-RFR map, an 81-leaf one with folds and undecided leaves, and a 3-FRR one with type II leaves."""
    from pcr_certify.certify.box import Box
    from pcr_certify.jobs import certify_robot
    from pcr_certify.regions.mapfile import write_map

    folder = tmp_path_factory.mktemp("readme")
    out = {}
    for name, word, box, eps in [("tiny", "RFR", Box((-0.01, -0.01, -0.1), (0.01, 0.01, 0.1)), (0.01, 0.01, 0.1)),
                                 ("folds", "RFR", Box((-0.03, -0.03, -0.1), (0.03, 0.03, 0.1)), (0.01, 0.01, 0.1)),
                                 ("type2", "FRR", Box((-0.006, -0.006, -0.06), (-0.003, 0.0, -0.03)), (0.003, 0.003, 0.03))]:
        doc, _ = certify_robot(reference_robot(word), box, eps)
        write_map(folder / f"{name}.json", doc)
        out[name] = folder / f"{name}.json"
    out["folder"] = folder
    return out


def printed_json(capsys, *argv, code=0):
    capsys.readouterr()
    assert main([str(a) for a in argv]) == code
    return json.loads(capsys.readouterr().out)


def test_ik_json_fields_are_the_readmes(capsys):
    check_fields("ik --json", [printed_json(capsys, "ik", EXAMPLES / f"3-{w}.toml", "--pose", "0", "0", "0", "--json")
                               for w in ("RFR", "PFR", "FRR")])


def test_run_json_fields_are_the_readmes(capsys, tmp_path):
    out = printed_json(capsys, "run", EXAMPLES / "3-RFR.toml", "--box", "-0.03", "0.03", "-0.03", "0.03", "-0.1", "0.1",
                       "--eps", "0.01", "0.01", "0.1", "--workers", "1", "--quiet", "--aspect", "home", "--json",
                       "--out", tmp_path / "m.json")
    assert out["map"] == str(tmp_path / "m.json") and out["zones"]["disc"]["limited_by"]
    check_fields("run --json", [out])


def test_verify_json_fields_are_the_readmes(capsys, maps, tmp_path):
    good = printed_json(capsys, "verify", maps["tiny"], "--json", "--workers", "1")
    lines = [json.loads(line) for line in maps["tiny"].read_text().splitlines()]
    leaf = next(r for r in lines if isinstance(r, list) and r[0] == "F" and any(md[0] == "regular" for md in r[4]))
    mode = next(md for md in leaf[4] if md[0] == "regular")
    mode[1] = -mode[1]                                  # a regular mode's sign flipped: det J's proof says otherwise
    (tmp_path / "bad.json").write_text("\n".join(json.dumps(r) for r in lines) + "\n")
    bad = printed_json(capsys, "verify", tmp_path / "bad.json", "--json", "--workers", "1", code=1)
    assert good["verified"] is True and bad["verified"] is False and bad["error"]
    check_fields("verify --json", [good, bad])


def test_query_json_fields_are_the_readmes(capsys, maps):
    from pcr_certify.regions.mapfile import load_map

    outputs = []
    for name in ("folds", "type2"):
        m = load_map(maps[name])
        kinds = [lambda lf: lf.modes and all(md.status == "regular" for md in lf.modes),      # in the aspect
                 lambda lf: any(c.kind == "fold" for leg in lf.legs for c in leg),           # fold witnesses
                 lambda lf: any(md.status == "type2" for md in lf.modes),                   # type II witnesses
                 lambda lf: any(md.status == "undecided" for md in lf.modes),
                 lambda lf: not lf.modes]                                                    # no working mode
        for wanted in kinds:
            leaf = next((lf for lf in m.leaves if wanted(lf)), None)
            if leaf is None:
                continue
            pose = [lo + 0.37 * (hi - lo) for lo, hi in zip(leaf.box.lo, leaf.box.hi)]
            capsys.readouterr()
            code = main(["query", str(maps[name]), "--pose", *map(repr, pose), "--json"])
            out = json.loads(capsys.readouterr().out)
            assert code == out["exit_status"] in (0, 3, 4)
            outputs.append(out)
    check_fields("query --json", outputs)


def test_sweep_json_fields_are_the_readmes(capsys, tmp_path):
    text = (EXAMPLES / "3-RFR.toml").read_text().replace("x = [-0.03, 0.03]", "x = [-0.01, 0.01]") \
        .replace("y = [-0.03, 0.03]", "y = [-0.01, 0.01]").replace("phi = [-0.3, 0.3]", "phi = [-0.1, 0.1]")
    (tmp_path / "small.toml").write_text(text)
    (tmp_path / "sweep.toml").write_text('[sweep]\nbase = "small.toml"\neps = 0.5\nworkers = 1\nzone_tol = 0.1\n\n'
                                         "[parameters]\nlink_length = [0.17, 0.18]\n")
    out = printed_json(capsys, "sweep", tmp_path / "sweep.toml", "--out", tmp_path / "t.csv", "--plot",
                       tmp_path / "t.png", "--json", "--quiet")
    assert [r["rank"] for r in out["rows"]] == [1, 2]
    check_fields("sweep --json", [out])


def test_the_zone_file_fields_are_the_readmes(capsys, maps, tmp_path):
    capsys.readouterr()
    assert main(["export", str(maps["folds"]), "--zones", str(tmp_path / "z.json")]) == 0
    check_fields("export --zones", [json.loads((tmp_path / "z.json").read_text())])


def test_plot_draws_the_aspect_and_the_zones(capsys, maps, tmp_path):
    capsys.readouterr()
    assert main(["plot", str(maps["folds"]), "aspect", "--out", str(tmp_path / "a.svg")]) == 0
    svg = (tmp_path / "a.svg").read_text()
    assert 'id="aspect-outline' in svg and 'id="zone-disc-lower' in svg and 'id="zone-box' in svg


def test_the_sweep_warns_where_its_ranking_means_little():
    from pcr_certify.sweep import sweep_warnings

    rows = [dict(rank=1, candidate="a", aspect_volume_fraction=0.10, undecided_fraction=0.90),
            dict(rank=2, candidate="b", aspect_volume_fraction=0.05, undecided_fraction=0.01),
            dict(rank=3, candidate="c", aspect_volume_fraction=0.00, undecided_fraction=0.30)]
    warnings = sweep_warnings(rows, 1 / 8)
    assert any(w.startswith("a: 90% of X0 is undecided at eps = 1/8") for w in warnings)
    assert any(w.startswith("c: 30% of X0 is undecided") for w in warnings)
    assert not any(w.startswith("b:") for w in warnings)
    # a over b is settled (0.10 >= 0.05 + 0.01); b over c is not (0.05 < 0.00 + 0.30)
    assert any("1 of 2 neighbouring ranks are not settled" in w and "ranks 2-3" in w for w in warnings)
    assert sweep_warnings([dict(rows[1], rank=1)], 1 / 8) == []
