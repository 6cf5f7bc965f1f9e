"""pcr-certify: certified singularity maps of planar 3-DOF parallel continuum robots."""

__version__ = "0.1.0"
