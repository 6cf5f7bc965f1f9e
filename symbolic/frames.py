"""A leg's generated functions in the pose frame: the pose (x, y, phi) itself as the leg's own coordinates.

A leg's closure is generated twice from one derivation: ``closure`` in the
pose, and ``leg_closure`` in the leg's own coordinates w(pose), the few the
leg sees the pose through.  A claim proven over a box of w holds for every
pose box whose image lies inside it, which is what lets leg boxes be shared.
But the smallest box of w holding a pose box's image is larger than the
image, and near a fold (where a leg's two roots meet) its corners may cross
the fold that the image itself stays clear of; there no claim over a box of w
can be proven, and one over the pose box itself can.

``pose_frame(fns)`` presents ``closure`` and its derivatives under the names
of ``leg_closure`` and its derivatives, with w = (x, y, phi), so that every
enclosure and search written for a leg's own coordinates runs unchanged on
the pose box.  The two closures are one function (``tests/test_generated.py``
checks it at drawn poses), so a cell proven in either frame is the same claim.
"""

from __future__ import annotations

import inspect

from ._generated import LegFunctions

__all__ = ["POSE_DIM", "pose_frame", "is_pose_frame"]

POSE_DIM = 3      # no leg sees the pose through three coordinates of its own (``leg_dim`` is 1 or 2)


def _identity(m, x, y, phi, *params):
    return (x, y, phi)


def _identity_jacobian(m, x, y, phi, *params):
    return (x, y, phi, 1, 0, 0, 0, 1, 0, 0, 0, 1)


def _identity_hessian(m, x, y, phi, *params):
    return (0,) * 18


def pose_frame(fns: LegFunctions) -> LegFunctions:
    """The leg's functions with the pose as its coordinates (see the module docstring)."""
    assert fns.leg_dim < POSE_DIM, "a leg box and a pose box would not be told apart by their dimension"
    # the closure in the pose sees every parameter of the leg (its anchors too), not only those of w's closure
    parameters = tuple(inspect.signature(fns.closure).parameters)[5:]      # after m, x, y, phi, k
    return fns._replace(leg_dim=POSE_DIM, leg_parameters=parameters, leg_closure=fns.closure,
                        leg_closure_gradient=fns.closure_gradient, leg_closure_hessian=fns.closure_hessian,
                        leg_coordinates=_identity, leg_coordinates_jacobian=_identity_jacobian,
                        leg_coordinates_hessian=_identity_hessian)


def is_pose_frame(lo) -> bool:
    """A box's corner ``lo`` is one of the pose frame (three coordinates), not of a leg's own (one or two)."""
    return len(lo) == POSE_DIM
