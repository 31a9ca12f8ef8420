"""Versions of Python, the platform and the packages a run depends on (recorded in ``config.json``)."""

from __future__ import annotations

import importlib.metadata
import platform
import sys

__all__ = ["RECORDED_PACKAGES", "package_versions"]

RECORDED_PACKAGES: tuple[str, ...] = (
    "vicbench",
    "numpy",
    "scipy",
    "gymnasium",
    "mujoco",
    "pin",
    "qpsolvers",
    "clarabel",
    "scikit-learn",
    "pandas",
    "matplotlib",
)
"""Distributions whose versions are recorded (``None`` when not installed)."""


def package_versions() -> dict[str, str | None]:
    """``{"python": ..., "platform": ..., <distribution>: version or None}`` (no package is imported)."""
    out: dict[str, str | None] = {"python": sys.version.split()[0], "platform": platform.platform()}
    for name in RECORDED_PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out
