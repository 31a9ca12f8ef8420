"""Which MuJoCo release vicbench's shipped results were made with, and a warning when another one runs.

The shipped reference (``vicbench/data/reference_default.npz``), the REPORTs' numbers and the episode hashes
come from closed-loop simulations whose trajectories depend on the physics engine's floating-point path. A new
MuJoCo release changes that path: with MuJoCo 4.2.0 instead of 4.1.0, ``vicbench teach`` + ``vicbench learn``
with the default seeds give a reference 3.3e-5 m (x_d) and 8.3e-3 N (F_d) away from the shipped one, with
4.1.0 1e-15 m and 2.6e-13 N (measured 2026-12-25 at ``ba892c7``, ``docs/benchmark.md``, "What is
reproducible"). So the
package pins MuJoCo to :data:`MUJOCO_SERIES` (``pyproject.toml``; a test holds the two together), and a
process that runs another release (installed by hand) is told when it builds a model (once per process: the
default warning filter shows a warning once per calling line, and one line builds every model). The shipped
results were made with 4.1.0; a later patch release of the series is assumed to keep the physics, which has
not been measured.
"""

from __future__ import annotations

import warnings

from vicbench.errors import PhysicsVersionWarning

__all__ = ["MUJOCO_SERIES", "PhysicsVersionWarning", "check_mujoco", "series"]

MUJOCO_SERIES = "4.1"
"""The MuJoCo release series (major.minor) the shipped reference and the published numbers were made with."""


def series(version: str) -> str:
    """``"4.1"`` of ``"4.1.0"`` (the first two dot-separated fields)."""
    return ".".join(version.split(".")[:2])


def check_mujoco(version: str | None = None) -> bool:
    """Whether ``version`` (default: the installed MuJoCo's) is of :data:`MUJOCO_SERIES`.

    If not, warns (:class:`PhysicsVersionWarning`; Python's default filter shows it once per calling line):
    results run, but differ from the shipped ones beyond the last digits the docs promise.
    """
    if version is None:
        import mujoco

        version = mujoco.__version__
    if series(version) == MUJOCO_SERIES:
        return True
    warnings.warn(
        f"MuJoCo {version}: vicbench's shipped reference and published numbers were made with MuJoCo "
        f"{MUJOCO_SERIES}.x; another release changes the simulated trajectories (a regenerated reference "
        f"moved 3.3e-5 m with 4.2.0), so results will not match them bit for bit. "
        f"pip install 'mujoco=={MUJOCO_SERIES}.*' 'dm-control<1.0.54' to reproduce them.",
        PhysicsVersionWarning,
        stacklevel=2,
    )
    return False
