"""A robot as data: its design, three legs' parameters, home pose and workspace.

Nothing here reads files (``regions.robot_file`` does) or knows about boxes;
a :class:`Robot` is what every evaluator and the certification engine are
handed.  Lengths in metres, angles in radians, curvatures in 1/m.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

from flint import arb, ctx

from .designs import DESIGNS, Design

__all__ = ["Leg", "Robot", "symmetric_legs", "full_circle_curvature"]


@functools.lru_cache(maxsize=1024)
def full_circle_curvature(link_length: float) -> float:
    """The largest double k with k * l <= 2 pi exactly (the closed-circle limit).

    Decided at a fixed 256 bits, whatever the caller's working precision: k * l of two doubles is
    exact there and 2 pi within 2^-250, so each step is decided.  At the caller's precision a
    comparison it cannot decide kept a k one ulp too large (3-PRF's 34.90658503988659 at 53 bits,
    34.906585039886586 at 106), and the engine and the checker, at two precisions, saw two ranges.
    """
    old = ctx.prec
    ctx.prec = 256
    try:
        k = 2 * math.pi / link_length
        while not arb(k) * arb(link_length) <= 2 * arb.pi():
            k = math.nextafter(k, 0.0)
        while arb(math.nextafter(k, math.inf)) * arb(link_length) <= 2 * arb.pi():
            k = math.nextafter(k, math.inf)
        return k
    finally:
        ctx.prec = old


@dataclass(frozen=True)
class Leg:
    """One leg's parameters, as kinematics.md names them."""

    word: str
    a: tuple[float, float]                   # base point a_i, fixed frame
    b: tuple[float, float]                   # platform point b_i, moving frame
    link_length: float                       # l
    link_angle: float | None = None          # psi: link frame angle (base, or moving frame)
    rigid_length: float | None = None        # L (FRR, RRF)
    prismatic_angle: float | None = None     # sigma: angle of the prismatic axis in its body
    curvature_limits: tuple[float, float] | None = None  # [k_min, k_max]; None: +-2 pi / l
    stroke_limits: tuple[float, float] | None = None     # [s_min, s_max]; None: unlimited
    # manufacturing / calibration tolerances: (parameter name, lo, hi) for parameters known only to
    # lie in [lo, hi] (names as in Design.parameters: ax ay bx by l psi L sigma); the fields above
    # then hold a nominal value inside, which only steers the search
    tolerances: tuple[tuple[str, float, float], ...] = ()

    @property
    def design(self) -> Design:
        return DESIGNS[self.word]

    @property
    def k_range(self) -> tuple[float, float]:
        """The curvature limits; by default the closed circle of the longest link in tolerance."""
        if self.curvature_limits is not None:
            return self.curvature_limits
        longest = max([self.link_length] + [hi for name, _, hi in self.tolerances if name == "l"])
        k = full_circle_curvature(longest)
        return (-k, k)

    def parameters(self) -> tuple[float, ...]:
        """The (nominal) values the generated evaluators take, in ``Design.parameters`` order."""
        values = {"ax": self.a[0], "ay": self.a[1], "bx": self.b[0], "by": self.b[1],
                  "l": self.link_length, "psi": self.link_angle, "L": self.rigid_length,
                  "sigma": self.prismatic_angle}
        return tuple(values[name] for name in self.design.parameters)

    def parameter_ranges(self) -> tuple[tuple[float, float], ...]:
        """Each parameter as [lo, hi]: its tolerance, or the point [v, v]; what every proof must cover."""
        tol = {name: (lo, hi) for name, lo, hi in self.tolerances}
        return tuple(tol.get(name, (v, v)) for name, v in zip(self.design.parameters, self.parameters()))

    def with_parameters(self, values: dict) -> "Leg":
        """The same leg with some parameters replaced by exact values (a robot inside the tolerances)."""
        fields = {"l": "link_length", "psi": "link_angle", "L": "rigid_length", "sigma": "prismatic_angle"}
        a, b = list(self.a), list(self.b)
        changes: dict = {"tolerances": ()}
        for name, v in values.items():
            if name in ("ax", "ay"):
                a["xy".index(name[1])] = v
            elif name in ("bx", "by"):
                b["xy".index(name[1])] = v
            else:
                changes[fields[name]] = v
        return replace(self, a=tuple(a), b=tuple(b), **changes)


@dataclass(frozen=True)
class Robot:
    design: str                                   # the word, 'RFR' ... 'FPR'
    legs: tuple[Leg, Leg, Leg]
    home_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    workspace: tuple[tuple[float, float], tuple[float, float], tuple[float, float]] = (
        (-0.05, 0.05), (-0.05, 0.05), (-0.5, 0.5))
    home_curvatures: tuple[float, float, float] | None = None  # home posture: root nearest these
    name: str = ""
    source: dict = field(default_factory=dict, compare=False, repr=False)  # what the file said

    @property
    def design_name(self) -> str:
        return f"3-{self.design}"

    def with_legs(self, legs) -> "Robot":
        return replace(self, legs=tuple(legs))

    def with_stroke_limits(self, limits: dict) -> "Robot":
        """The robot with leg i's slider limited to ``limits[i]`` = (s_min, s_max) m (None: unlimited); the legs
        not named keep theirs.  ValueError for a leg with no prismatic joint."""
        for i in limits:
            if self.legs[i].design.prismatic is None:
                raise ValueError(f"leg {i + 1} of {self.design_name} ({self.legs[i].word}) has no slider to limit")
        return self.with_legs(replace(leg, stroke_limits=limits[i]) if i in limits else leg
                              for i, leg in enumerate(self.legs))


def symmetric_legs(word: str, *, base_radius: float, platform_radius: float, link_length: float,
                   leg_angles: tuple[float, float, float] = tuple(math.radians(t) for t in (90, 210, 330)),
                   twist: float = 0.0, rigid_length: float | None = None,
                   link_angle_offset: float | None = None, prismatic_angle_offset: float | None = None,
                   curvature_limits=None, stroke_limits=None) -> tuple[Leg, Leg, Leg]:
    """Expand the symmetric shorthand into three legs (kinematics.md's conventions).

    ``a_i = R_b (cos t_i, sin t_i)``, ``b_i = r_p (cos(t_i + twist), sin(t_i + twist))``.
    A base-mounted link frame has ``psi_i = t_i + 90 deg`` (pointing inward), a
    platform-mounted one ``psi_i = t_i + twist - 90 deg`` (outward, moving
    frame); ``link_angle_offset`` replaces the +-90 deg.  A base prismatic axis
    is tangential (``sigma_i = t_i + 90 deg``), a platform one radial
    (``sigma_i = t_i + twist``), a link-end one continues the link
    (``sigma = 90 deg``, ``d2 = (0, 1)``); ``prismatic_angle_offset`` is added
    to those.
    """
    d = DESIGNS[word]
    legs = []
    for t in leg_angles:
        tp = t + twist
        psi = None
        if d.link_frame == "base":
            psi = t + (math.pi / 2 if link_angle_offset is None else link_angle_offset)
        elif d.link_frame == "platform":
            psi = tp + (-math.pi / 2 if link_angle_offset is None else link_angle_offset)
        sigma = None
        if d.prismatic is not None:
            base_sigma = {"base": t + math.pi / 2, "platform": tp, "link-end": math.pi / 2}[d.prismatic]
            sigma = base_sigma + (prismatic_angle_offset or 0.0)
        legs.append(Leg(
            word=word,
            a=(base_radius * math.cos(t), base_radius * math.sin(t)),
            b=(platform_radius * math.cos(tp), platform_radius * math.sin(tp)),
            link_length=link_length,
            link_angle=psi,
            rigid_length=rigid_length if d.has_rigid_length else None,
            prismatic_angle=sigma,
            curvature_limits=curvature_limits,
            stroke_limits=stroke_limits if d.prismatic is not None else None,
        ))
    return tuple(legs)
