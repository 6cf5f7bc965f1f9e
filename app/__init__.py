"""pcr-certify: certified singularity maps of planar 3-DOF parallel continuum robots.

One import package: ``pcr_certify.symbolic`` (the kinematics), ``pcr_certify.certify`` (boxes,
enclosures, proofs), ``pcr_certify.regions`` (maps, the checker, analysis, pictures, reports),
and at this level the application: the command line, certification jobs and sweeps.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("pcr-certify")      # one place: pyproject.toml
except PackageNotFoundError:                  # pragma: no cover - run from an uninstalled tree
    __version__ = "0+unknown"
