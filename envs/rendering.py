"""Off-screen rendering for ``render_mode="rgb_array"``: pick an OpenGL backend that works, or say why none does.

MuJoCo chooses its OpenGL backend once, from ``MUJOCO_GL``, when ``mujoco`` is first imported; unset, it
is GLFW, which needs a display: on a headless machine the first frame then fails deep inside MuJoCo
(``mujoco.FatalError: gladLoadGL error`` after GLFW warnings). :func:`make_renderer` decides instead:

1. ``MUJOCO_GL`` set: the user's choice (``egl``/``osmesa`` even when set after ``mujoco`` was imported);
   a failure is a :class:`ConfigError` naming the variable and its value.
2. otherwise, with a display: MuJoCo's default (GLFW).
3. otherwise (headless): ``egl``, then ``osmesa``, the first whose context can be created, checked in a
   child interpreter (a broken OpenGL stack can end the process that tries it, and PyOpenGL fixes its
   platform once per process); the answer is kept for the process. None works: a :class:`ConfigError`
   with each backend's reason and what to install.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from typing import Any

from vicbench.envs.display import human_render_available
from vicbench.errors import ConfigError

__all__ = ["DEFAULT_CONTROL_DT", "HEADLESS_BACKENDS", "headless_backend", "make_renderer", "render_fps"]

DEFAULT_CONTROL_DT: float = 0.001
"""Seconds per env step with the default parameters (1 ms tick, ``decision_every = 1``)."""

HEADLESS_BACKENDS: tuple[str, ...] = ("egl", "osmesa")
"""Backends tried, in this order, when ``MUJOCO_GL`` is unset and there is no display."""

_INSTALL_HINT = (
    "install an off-screen OpenGL library (EGL: e.g. `apt-get install libegl1`; OSMesa: `apt-get install "
    "libosmesa6`) or set MUJOCO_GL to a backend that works here"
)
_PROBE = (
    "import os, sys\n"
    "os.environ['MUJOCO_GL'] = sys.argv[1]\n"
    "import mujoco\n"
    "ctx = mujoco.GLContext(8, 8)\n"
    "ctx.make_current()\n"
    "ctx.free()\n"
)
_PROBE_TIMEOUT_S = 120.0


def render_fps(control_dt: float | None) -> int:
    """Frames per second of ``metadata["render_fps"]``: one frame per env step, ``round(1 / control_dt)``.

    As Gymnasium's MuJoCo environments do (``1 / (timestep * frame_skip)``), so a video of one frame per
    step (``RecordVideo``) plays in real time: 1000 fps at one tick per step, 50 fps at
    ``decision_every=20``. ``None`` (the class, before ``__init__``): the default step.
    """
    dt = DEFAULT_CONTROL_DT if control_dt is None else float(control_dt)
    return max(1, round(1.0 / dt))


def _probe(backend: str) -> str:
    """'' if a ``backend`` context can be created in a child interpreter, else the reason."""
    env = {**os.environ, "MUJOCO_GL": backend}
    env.pop("PYOPENGL_PLATFORM", None)
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE, backend],
            env=env,
            capture_output=True,
            text=True,
            timeout=_PROBE_TIMEOUT_S,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{type(exc).__name__}: {exc}"
    if proc.returncode == 0:
        return ""
    lines = [line.strip() for line in proc.stderr.strip().splitlines() if line.strip()]
    return lines[-1] if lines else f"exit status {proc.returncode}"


@functools.cache
def headless_backend() -> tuple[str | None, tuple[tuple[str, str], ...]]:
    """The first of :data:`HEADLESS_BACKENDS` that works here (or None) and each failed one's reason."""
    failures = []
    for backend in HEADLESS_BACKENDS:
        reason = _probe(backend)
        if not reason:
            return backend, tuple(failures)
        failures.append((backend, reason))
    return None, tuple(failures)


def _context_class(backend: str) -> Any:
    """The ``GLContext`` class of ``backend``, imported in this process (PyOpenGL's platform set for it)."""
    platform = os.environ.get("PYOPENGL_PLATFORM")
    if platform is not None and platform.lower() != backend and "OpenGL" in sys.modules:
        raise ConfigError(
            f"render_mode='rgb_array': the {backend} backend works here, but this process already loaded "
            f"PyOpenGL for {platform!r}; set MUJOCO_GL={backend} before starting Python"
        )
    os.environ["PYOPENGL_PLATFORM"] = backend
    if backend == "egl":
        from mujoco.egl import GLContext
    else:
        from mujoco.osmesa import GLContext
    return GLContext


def _renderer_with(context_class: Any, model: Any, height: int, width: int) -> Any:
    """``mujoco.Renderer`` built on ``context_class`` instead of the backend MuJoCo chose at import."""
    import mujoco
    from mujoco.rendering.classic import gl_context

    chosen = gl_context.GLContext
    gl_context.GLContext = context_class  # read once, by Renderer.__init__
    try:
        return mujoco.Renderer(model, height=height, width=width)
    finally:
        gl_context.GLContext = chosen


def make_renderer(model: Any, height: int, width: int) -> Any:
    """A ``mujoco.Renderer`` for ``model`` that works on this machine, or a :class:`ConfigError` saying why not."""
    import mujoco

    requested = os.environ.get("MUJOCO_GL", "").strip()
    if requested.lower() in HEADLESS_BACKENDS:  # also when set after mujoco was imported
        try:
            return _renderer_with(_context_class(requested.lower()), model, height, width)
        except ConfigError:
            raise
        except Exception as exc:
            raise ConfigError(
                f"render_mode='rgb_array': MuJoCo cannot render with MUJOCO_GL={requested!r} "
                f"({type(exc).__name__}: {exc}); unset MUJOCO_GL to let vicbench try "
                f"{' then '.join(HEADLESS_BACKENDS)}, or {_INSTALL_HINT}"
            ) from exc
    if requested or human_render_available():
        try:
            return mujoco.Renderer(model, height=height, width=width)
        except Exception as exc:
            where = f"MUJOCO_GL={requested!r}" if requested else "the display's default backend (GLFW)"
            raise ConfigError(
                f"render_mode='rgb_array': MuJoCo cannot render with {where} ({type(exc).__name__}: {exc}); "
                f"unset MUJOCO_GL on a headless machine to let vicbench try {' then '.join(HEADLESS_BACKENDS)}, or "
                + _INSTALL_HINT
            ) from exc
    backend, failures = headless_backend()
    if backend is None:
        reasons = "; ".join(f"{b}: {r}" for b, r in failures)
        raise ConfigError(
            f"render_mode='rgb_array': no display and no off-screen OpenGL backend works here ({reasons}); "
            + _INSTALL_HINT
        )
    return _renderer_with(_context_class(backend), model, height, width)
