"""Hypothesis profiles: one for CI, one for a developer's machine; chosen by the environment.

``HYPOTHESIS_PROFILE=ci|dev`` picks one explicitly; otherwise ``CI`` set to anything but
``""``, ``0`` or ``false`` (GitHub Actions and most CI services set ``CI=true``; ``.ci/run``
should export ``CI=1``) picks ``ci``, and its absence ``dev``.

Both profiles keep the properties random (no ``derandomize``): a property that fails for
some seed is a failing property, and the cure is a correct bound, not a fixed seed.  Both
have no deadline: the team's rule is no timed unit tests, and a 2-core machine shared with
other jobs makes any deadline a false alarm.  For the same reason ``too_slow`` (data
generation slower than Hypothesis expects) is suppressed: it measures the machine, not
the property.

``ci``: a failure prints the ``@reproduce_failure`` blob (with ``--hypothesis-seed``, it
reproduces the run), and there is no example database, so a run on a fresh clone depends
on its seed alone and leaves nothing behind that a later run would replay.

``dev``: the local example database under ``.hypothesis/`` (git-ignored) replays a
failure found earlier until it is fixed.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings


def _truthy(value: str | None) -> bool:
    return value is not None and value.strip().lower() not in ("", "0", "false", "no")


settings.register_profile("ci", deadline=None, print_blob=True, database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, suppress_health_check=[HealthCheck.too_slow])

PROFILE = os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if _truthy(os.environ.get("CI")) else "dev")
settings.load_profile(PROFILE)


def pytest_report_header(config):
    return f"hypothesis profile: {PROFILE} (HYPOTHESIS_PROFILE, else CI)"
