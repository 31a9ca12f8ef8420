"""The environments' interface, declared once: conditions, observation keys, and the env's string options.

* :data:`CONDITIONS` drives the registered Gymnasium ids (``vicbench.ENV_IDS``),
  the env's ``condition`` check, the dm_control loader and the table in docs/environments.md.
* :data:`OBSERVATION` drives the observation space (:func:`observation_bounds`,
  :func:`observation_space`), the RL scaling (:func:`rl_scales`, the RL vector's
  keys and factors) and the table in docs/environments.md; a test checks that the observation the
  env returns has exactly these keys, shapes and bounds.
* The episode record's fields are declared beside the record
  (:data:`vicbench.episode_record.RECORD_FIELDS`), where the metrics read them.
* :class:`SafetySignal` (and :class:`vicbench.optimize.DampingModel` for
  ``tank_damping`` and the OS policy's ``damping``) are the string options as
  enums; the old strings are their values and are still accepted.

This module imports no simulator: ``import vicbench`` reads it to register the environments.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from vicbench.options import OptionEnum

__all__ = [
    "CONDITIONS",
    "OBSERVATION",
    "REFERENCE_COLUMNS",
    "ConditionSpec",
    "ObservationKey",
    "SafetySignal",
    "conditions_markdown",
    "env_ids",
    "observation_bounds",
    "observation_keys",
    "observation_markdown",
    "observation_space",
    "rl_scales",
]


class SafetySignal(OptionEnum):
    """Which force the safety monitor compares with F_max."""

    ESTIMATE = "estimate"
    """The robot's F_ext_hat from the momentum observer, as on the real robot."""
    TRUE = "true"
    """MuJoCo's sponge-table contact force."""


class ConditionSpec(NamedTuple):
    """A benchmark condition: its name, the Gymnasium id registered for it, and what it means."""

    name: str
    env_id: str
    description: str


CONDITIONS: tuple[ConditionSpec, ...] = (
    ConditionSpec("nominal", "vicbench/TableCleaning-v0", "The cleaning task in nominal conditions (paper Fig. 5)."),
    ConditionSpec(
        "disturbed",
        "vicbench/TableCleaningDisturbed-v0",
        "The cleaning task with the paper's six disturbances (Fig. 6), see the disturbance table.",
    ),
    ConditionSpec(
        "random",
        "vicbench/TableCleaningRandom-v0",
        "The cleaning task with a random disturbance program drawn at every reset, see the random programs.",
    ),
)


def env_ids() -> dict[str, str]:
    """Condition name -> registered Gymnasium id."""
    return {c.name: c.env_id for c in CONDITIONS}


Bound = float | str
"""A number, or the name of a quantity known when the env is built: ``"k_min"``, ``"k_max"`` (the QP's
stiffness bounds, per axis), ``"last_phase"`` (index of the reference's last phase), ``"<key>_min"`` /
``"<key>_max"`` for the reference keys (the smallest / largest value of that quantity, per axis, over the
reference the env follows: the observation reads that grid, holding its last sample at the end) and
``"episode_seconds"`` (the longest episode: its ticks times the tick, with ``max_episode_seconds``).
Physical bounds are declared where they exist; a quantity with none (the robot's state and force
estimate, the tank, which as an observer may drift) stays infinite."""


class ObservationKey(NamedTuple):
    """One entry of the observation ``Dict``: float64 array of ``shape``, in ``unit``, within ``[low, high]``.

    ``rl_scale``: the RL vector holds value / rl_scale (``None``: the key is not in the RL vector).
    """

    name: str
    shape: tuple[int, ...]
    unit: str
    low: Bound
    high: Bound
    rl_scale: float | None
    description: str


INF = math.inf

OBSERVATION: tuple[ObservationKey, ...] = (
    ObservationKey("pos", (3,), "m", -INF, INF, 1.0, "TCP position x"),
    ObservationKey("vel", (3,), "m/s", -INF, INF, 0.1, "TCP velocity xd"),
    ObservationKey("pos_error", (3,), "m", -INF, INF, 0.05, "e = x - x_d for the tick the next action drives"),
    ObservationKey(
        "force_est",
        (3,),
        "N",
        -INF,
        INF,
        20.0,
        "F_ext_hat from the momentum observer (force on the end-effector; +z when pressing on the table)",
    ),
    ObservationKey("ref_pos", (3,), "m", "ref_pos_min", "ref_pos_max", 1.0, "GMR reference x_d"),
    ObservationKey("ref_vel", (3,), "m/s", "ref_vel_min", "ref_vel_max", 0.1, "GMR reference xd_d"),
    ObservationKey("ref_force", (3,), "N", "ref_force_min", "ref_force_max", 20.0, "GMR reference F_d"),
    ObservationKey(
        "ref_force_std",
        (3,),
        "N",
        "ref_force_std_min",
        "ref_force_std_max",
        5.0,
        "GMR standard deviation of F_d",
    ),
    ObservationKey("stiffness_prev", (3,), "N/m", "k_min", "k_max", 1000.0, "k applied at the last tick"),
    ObservationKey(
        "damping_prev",
        (3,),
        "N s/m",
        0.0,
        INF,
        None,
        "diagonal of the translational damping the controller applied at the last tick (not in the RL vector, "
        "whose layout predates it: adding it would change the vector and every trained model)",
    ),
    ObservationKey(
        "tank_energy",
        (1,),
        "J",
        -INF,
        INF,
        5.0,
        "the paper's energy tank, run as an observer of whatever stiffness is applied",
    ),
    ObservationKey("time", (1,), "s", 0.0, "episode_seconds", 60.0, "time since reset"),
    ObservationKey(
        "phase",
        (1,),
        "1",
        -1.0,
        "last_phase",
        10.0,
        "task phase: stroke i -> 2 i (touch-down to lift-off), return i -> 2 i + 1; "
        "-1 before the first stroke and after the last",
    ),
    ObservationKey(
        "damping_force_prev",
        (3,),
        "N",
        -INF,
        INF,
        None,
        "D_prev xd: the full translational damping matrix the controller applied at the last tick times the "
        "current velocity (the interaction model's damping term; with tank_damping='applied' the tank stores "
        "xd^T D_prev xd = damping_force_prev . vel). Not in the RL vector, like damping_prev",
    ),
)
"""The observation ``Dict``, in order (float64, world frame, SI units)."""


def observation_keys() -> tuple[str, ...]:
    """The observation's keys, in order."""
    return tuple(o.name for o in OBSERVATION)


def rl_scales() -> dict[str, float]:
    """Key -> scale of the RL observation vector, in the vector's order (keys without a scale left out)."""
    return {o.name: o.rl_scale for o in OBSERVATION if o.rl_scale is not None}


def _bound(value: Bound, shape: tuple[int, ...], known: dict[str, np.ndarray]) -> np.ndarray:
    if isinstance(value, str):
        return np.broadcast_to(np.asarray(known[value], dtype=np.float64), shape).copy()
    return np.full(shape, float(value), dtype=np.float64)


REFERENCE_COLUMNS: dict[str, slice] = {
    "ref_pos": slice(0, 3),
    "ref_vel": slice(3, 6),
    "ref_force": slice(6, 9),
}
"""Reference observation key -> its columns of the reference grid ``[x_d, xd_d, F_d]``."""


def observation_bounds(
    params: Any,
    n_phases: int,
    *,
    reference_mean: np.ndarray | None = None,
    reference_force_std: np.ndarray | None = None,
    episode_ticks: int | None = None,
) -> dict[str, tuple[tuple[int, ...], np.ndarray, np.ndarray]]:
    """Key -> (shape, low, high) for an env with ``params`` (a ``TableCleaningParams``) and ``n_phases`` phases.

    ``reference_mean`` ``(N, 9)`` and ``reference_force_std`` ``(N, 3)``: the grid the env follows, which
    bounds the reference keys; ``episode_ticks``: the longest episode, which bounds ``time``. Not given:
    those bounds are infinite (``ref_force_std`` from 0).
    """
    known: dict[str, np.ndarray] = {
        "k_min": np.array(params.qp.k_min, dtype=np.float64),
        "k_max": np.array(params.qp.k_max, dtype=np.float64),
        "last_phase": np.array(float(n_phases - 1)),
        "episode_seconds": np.array(INF if episode_ticks is None else episode_ticks * float(params.dt)),
    }
    columns = {
        key: None if reference_mean is None else reference_mean[:, cols] for key, cols in REFERENCE_COLUMNS.items()
    }
    columns["ref_force_std"] = reference_force_std
    for key, values in columns.items():
        floor = 0.0 if key == "ref_force_std" else -INF
        known[f"{key}_min"] = np.full(3, floor) if values is None else np.min(values, axis=0).astype(np.float64)
        known[f"{key}_max"] = np.full(3, INF) if values is None else np.max(values, axis=0).astype(np.float64)
    return {o.name: (o.shape, _bound(o.low, o.shape, known), _bound(o.high, o.shape, known)) for o in OBSERVATION}


def observation_space(
    params: Any,
    n_phases: int,
    *,
    reference_mean: np.ndarray | None = None,
    reference_force_std: np.ndarray | None = None,
    episode_ticks: int | None = None,
) -> Any:
    """The Gymnasium ``Dict`` space of :func:`observation_bounds`."""
    from gymnasium import spaces

    bounds = observation_bounds(
        params,
        n_phases,
        reference_mean=reference_mean,
        reference_force_std=reference_force_std,
        episode_ticks=episode_ticks,
    )
    return spaces.Dict(
        {name: spaces.Box(low, high, shape=shape, dtype=np.float64) for name, (shape, low, high) in bounds.items()}
    )


def _fmt_bound(value: Bound) -> str:
    if isinstance(value, str):
        return f"`{value}`"
    if math.isinf(value):
        return "-inf" if value < 0 else "inf"
    return f"{value:g}"


def observation_markdown() -> str:
    """The observation table of docs/environments.md (a test keeps the page in sync)."""
    lines = ["| key | shape | unit | range | RL scale | meaning |", "|---|---|---|---|---|---|"]
    for o in OBSERVATION:
        scale = "-" if o.rl_scale is None else f"{o.rl_scale:g}"
        shape = f"({', '.join(str(s) for s in o.shape)},)"
        lines.append(
            f"| `{o.name}` | {shape} | {o.unit} | [{_fmt_bound(o.low)}, {_fmt_bound(o.high)}] | {scale} "
            f"| {o.description} |"
        )
    return "\n".join(lines)


def conditions_markdown() -> str:
    """The conditions table of docs/environments.md (a test keeps the page in sync)."""
    lines = ["| condition | environment id | what |", "|---|---|---|"]
    lines += [f"| `{c.name}` | `{c.env_id}` | {c.description} |" for c in CONDITIONS]
    return "\n".join(lines)


ENV_KWARGS = (
    "reference",
    "disturbances",
    "params",
    "decision_every",
    "max_episode_seconds",
    "render_mode",
    "render_size",
)
"""The keyword arguments of the environments beside ``condition`` (which the env id sets): declared here so the
benchmark can check a sweep's ``kwarg.*`` keys without importing the simulation; a test keeps it equal to
``TableCleaningEnv.__init__``'s signature."""
