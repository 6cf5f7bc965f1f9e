"""Robot files: the nine examples load; every kind of bad file is one line, exit 2."""

from __future__ import annotations

import math

import pytest
from pcr_certify.cli import main
from pcr_certify.regions.robot_file import RobotFileError, load_robot
from pcr_certify.symbolic.designs import DESIGNS

from tests.helpers import EXAMPLES, reference_robot

BASE = """design = "3-FRR"
[geometry]
base_radius = 0.20
platform_radius = 0.05
link_length = 0.10
rigid_length = 0.10
[home]
pose = [0.0, 0.0, 0.0]
[workspace]
x = [-0.03, 0.03]
y = [-0.03, 0.03]
phi = [-0.3, 0.3]
"""


U = 2.0 ** -53   # unit roundoff


def polar_rounding(radius: float, angle: float) -> float:
    """How far two float evaluations of radius * (cos angle, sin angle) can differ when each rounds
    the angle once more (u |angle| each, cos and sin being 1-Lipschitz), cos or sin (1 ulp each) and
    the product (1 ulp each): 2 radius u (|angle| + 2)."""
    return 2 * radius * U * (abs(angle) + 2)


@pytest.mark.parametrize("word", list(DESIGNS))
def test_reference_robot_matches_kinematics_md(word):
    """The shipped reference robots are kinematics.md's geometry, to the rounding of computing it."""
    robot = reference_robot(word)
    assert robot.design == word
    d = DESIGNS[word]
    for leg, theta in zip(robot.legs, (90, 210, 330)):
        t = math.radians(theta)
        assert leg.a == pytest.approx((0.2 * math.cos(t), 0.2 * math.sin(t)), rel=0, abs=polar_rounding(0.2, t))
        tau = math.radians(10) if word in ("RFR", "PFR") else 0.0
        assert leg.b == pytest.approx((0.05 * math.cos(t + tau), 0.05 * math.sin(t + tau)), rel=0,
                                      abs=polar_rounding(0.05, t + tau))
        assert leg.link_length == (0.18 if word in ("RFR", "PFR", "PRF") else 0.10)
        assert leg.k_range[1] * leg.link_length <= 2 * math.pi
        if d.link_frame == "base":        # points inward; two sums, each rounded once
            assert leg.link_angle == pytest.approx(t + math.pi / 2, rel=0, abs=2 * U * (abs(t) + math.pi))
        elif d.link_frame == "platform":  # points outward, moving frame; four sums, each rounded once
            assert leg.link_angle == pytest.approx(t + tau - math.pi / 2, rel=0, abs=4 * U * (abs(t) + tau + math.pi / 2))
        if d.has_rigid_length:
            assert leg.rigid_length == 0.10


def test_shorthand_and_explicit_legs_give_the_same_robot(tmp_path):
    """Explicit legs written from the shorthand's values give the same robot.

    a and b are written with repr, so they read back exactly.  The link angle goes
    through math.degrees and back through math.radians: two products by rounded
    constants (180/pi, pi/180), each constant and each product within u relative, and
    the constants' product within 2u of 1: at most 6u |psi| apart.
    """
    robot = load_robot(_write(tmp_path, BASE))
    legs = "\n".join(
        f"[[legs]]\na = [{leg.a[0]!r}, {leg.a[1]!r}]\nb = [{leg.b[0]!r}, {leg.b[1]!r}]\n"
        f"link_length = 0.10\nrigid_length = 0.10\nlink_angle_deg = {math.degrees(leg.link_angle)!r}\n"
        for leg in robot.legs)
    text = BASE.split("[geometry]")[0] + legs + "[home]" + BASE.split("[home]")[1]
    explicit = load_robot(_write(tmp_path, text, "explicit.toml"))
    for l1, l2 in zip(robot.legs, explicit.legs):
        assert l1.a == l2.a and l1.b == l2.b
        assert l1.link_angle == pytest.approx(l2.link_angle, rel=0, abs=6 * U * abs(l1.link_angle))


def _write(tmp_path, text, name="robot.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


BAD = {
    "unknown design": (BASE.replace('"3-FRR"', '"3-XYZ"'), "design"),
    "missing key": (BASE.replace("rigid_length = 0.10\n", ""), "geometry.rigid_length"),
    "extra key": (BASE.replace("link_length = 0.10\n", "link_length = 0.10\ncolour = 3\n"), "geometry.colour"),
    "wrong type": (BASE.replace("base_radius = 0.20", 'base_radius = "big"'), "geometry.base_radius"),
    "negative length": (BASE.replace("link_length = 0.10", "link_length = -0.10"), "geometry.link_length"),
    "k_max > 2 pi / l": (BASE.replace("rigid_length = 0.10\n", "rigid_length = 0.10\ncurvature_limits = [-70.0, 70.0]\n"),
                         "geometry.curvature_limits"),
    "wrong vector length": (BASE.replace("pose = [0.0, 0.0, 0.0]", "pose = [0.0, 0.0]"), "home.pose"),
    "key of another design": (BASE.replace("rigid_length = 0.10\n", "rigid_length = 0.10\nstroke_limits = [0.0, 1.0]\n"),
                              "geometry.stroke_limits"),
    "empty interval": (BASE.replace("x = [-0.03, 0.03]", "x = [0.03, -0.03]"), "workspace.x"),
    "nan": (BASE.replace("base_radius = 0.20", "base_radius = nan"), "geometry.base_radius"),
    "home outside box": (BASE.replace("pose = [0.0, 0.0, 0.0]", "pose = [0.5, 0.0, 0.0]"), "home.pose"),
    "not toml": ("design = 3-FRR [[[", "(syntax)"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_robot_file_is_one_line_naming_file_and_key(case, tmp_path, capsys):
    text, key = BAD[case]
    path = _write(tmp_path, text)
    with pytest.raises(RobotFileError) as err:
        load_robot(path)
    assert err.value.key.startswith(key) and err.value.path == str(path)
    assert main(["ik", str(path), "--pose", "0", "0", "0"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and key in lines[0] and "expected" in lines[0]


def test_unreadable_file_is_one_line(tmp_path, capsys):
    missing = tmp_path / "nope.toml"
    assert main(["ik", str(missing), "--pose", "0", "0", "0"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert str(missing) in line
    binary = _write(tmp_path, "", "binary.toml")
    binary.write_bytes(b"\xff\xfe\x00garbage")
    assert main(["ik", str(binary), "--pose", "0", "0", "0"]) == 2


def test_examples_are_exactly_the_nine_designs():
    assert sorted(p.stem for p in EXAMPLES.glob("3-*.toml")) == sorted(f"3-{w}" for w in DESIGNS)


@pytest.mark.parametrize("link", [0.18, 0.1, 0.0999, 0.1001, 0.25, 1e-3, 0.123456789])
def test_the_closed_circle_limit_is_the_largest_double_within_it_at_any_precision(link):
    """k * l <= 2 pi for the default limit k, and not for the next double: checked with mpmath at 60
    digits (k * l of two doubles is exact there), whatever Arb's working precision when k is asked for."""
    import mpmath
    from flint import ctx
    from pcr_certify.symbolic.robot import full_circle_curvature

    old = ctx.prec
    try:
        seen = set()
        for prec in (12, 53, 106, 300):
            ctx.prec = prec
            seen.add(full_circle_curvature.__wrapped__(link))      # past the memo: computed at this precision
    finally:
        ctx.prec = old
    assert seen == {full_circle_curvature(link)}
    k = seen.pop()
    with mpmath.workdps(60):
        two_pi = 2 * mpmath.pi
        assert mpmath.mpf(k) * mpmath.mpf(link) <= two_pi < mpmath.mpf(math.nextafter(k, math.inf)) * mpmath.mpf(link)


@pytest.mark.parametrize("word", ["RFR", "RRF", "RFP", "RPF", "PFR", "PRF", "FRR", "FRP", "FPR"])
def test_stroke_limits_go_to_the_legs_named_and_only_to_legs_with_a_slider(word):
    """``Robot.with_stroke_limits``: the legs named get those limits and the others keep theirs (None in the
    examples); a design whose legs have no prismatic joint (3-RFR, 3-RRF, 3-FRR) refuses them, naming the leg."""
    robot = reference_robot(word)
    if DESIGNS[word].prismatic is None:
        with pytest.raises(ValueError, match=f"leg 2 of 3-{word}"):
            robot.with_stroke_limits({1: (-0.1, 0.1)})
        return
    limited = robot.with_stroke_limits({1: (-0.1, 0.1)})
    assert [leg.stroke_limits for leg in limited.legs] == [None, (-0.1, 0.1), None]
    assert limited.with_stroke_limits({0: (0.0, 0.2)}).legs[1].stroke_limits == (-0.1, 0.1)
    assert robot.legs[1].stroke_limits is None      # the robot itself is unchanged
