"""What a trial minimises: a documented score per training episode, averaged over the trial's episodes.

Per episode ``i`` of the trial's small suite (all ``--seeds`` training seeds of ``--condition``), with its
``episodes.csv`` row:

* ``rmse_i`` = ``force_rmse_z`` (N, F_z tracking error over the contact phases), or :data:`NO_CONTACT_RMSE`
  when the episode had no contact tick (it stopped first);
* ``stop_i`` = 1 if the episode ended on a safety stop, else 0;
* ``tank_i`` = seconds with the tank below its floor eps: ``tank_below_eps_steps * recorded_time / steps``.

Objectives (``--objective``), the trial's value being the mean over its episodes:

==================  ===========================================================================
``penalized_rmse``  (default) ``rmse_i + stop_penalty * stop_i + tank_penalty * tank_i``
``penalized_mae``   the same with ``force_mae_z`` in place of ``force_rmse_z``
``force_rmse_z``    ``rmse_i`` alone (safety stops and the tank are not scored)
``force_mae_z``     ``force_mae_z`` alone
==================  ===========================================================================

``stop_penalty`` (``--stop-penalty``, default :data:`DEFAULT_STOP_PENALTY` N per stop) and
``tank_penalty`` (``--tank-penalty``, default :data:`DEFAULT_TANK_PENALTY` N per second below eps) are in
newtons of RMSE, so a stop costs as much as 10 N more tracking error. A trial with a failed episode
(status not ok) has no value: Optuna records it as failed, with the episode's error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from vicbench.errors import ConfigError

__all__ = [
    "DEFAULT_OBJECTIVE",
    "DEFAULT_STOP_PENALTY",
    "DEFAULT_TANK_PENALTY",
    "NO_CONTACT_RMSE",
    "OBJECTIVES",
    "TrialScore",
    "check_objective",
    "episode_components",
    "score_trial",
]

OBJECTIVES: dict[str, str] = {
    "penalized_rmse": "mean F_z RMSE in contact + stop_penalty per safety stop + tank_penalty per second below eps",
    "penalized_mae": "mean F_z MAE in contact + stop_penalty per safety stop + tank_penalty per second below eps",
    "force_rmse_z": "mean F_z RMSE in contact (no penalties)",
    "force_mae_z": "mean F_z MAE in contact (no penalties)",
}
"""``--objective`` choices and what each minimises (module doc)."""

DEFAULT_OBJECTIVE: str = "penalized_rmse"
DEFAULT_STOP_PENALTY: float = 10.0
"""N of objective per safety stop."""
DEFAULT_TANK_PENALTY: float = 100.0
"""N of objective per second with the tank below eps (0.1 N per tick at 1 kHz)."""
NO_CONTACT_RMSE: float = 60.0
"""The force error [N] scored for an episode without a contact tick: the paper's F_max."""


def check_objective(name: Any) -> str:
    """``name`` if it is one of :data:`OBJECTIVES`, else a :class:`ConfigError` listing them."""
    if not isinstance(name, str) or name not in OBJECTIVES:
        raise ConfigError(f"--objective: {name!r} is not one of {', '.join(OBJECTIVES)}")
    return name


def _float(row: Mapping[str, Any], key: str) -> float:
    value = row.get(key)
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


def episode_components(row: Mapping[str, Any]) -> dict[str, float]:
    """``force_rmse_z``, ``force_mae_z`` (NaN: :data:`NO_CONTACT_RMSE`), ``safety_stop`` 0/1, ``tank_below_eps_s``."""
    rmse = _float(row, "force_rmse_z")
    mae = _float(row, "force_mae_z")
    steps = _float(row, "steps")
    below = _float(row, "tank_below_eps_steps")
    recorded = _float(row, "recorded_time")
    tank_s = below * recorded / steps if steps > 0 and math.isfinite(below) and math.isfinite(recorded) else 0.0
    stop = row.get("safety_stop")
    return {
        "force_rmse_z": rmse if math.isfinite(rmse) else NO_CONTACT_RMSE,
        "force_mae_z": mae if math.isfinite(mae) else NO_CONTACT_RMSE,
        "safety_stop": 1.0 if stop is True or str(stop).lower() == "true" else 0.0,
        "tank_below_eps_s": float(tank_s),
    }


@dataclass(frozen=True)
class TrialScore:
    """A trial's objective and what it is made of (means over its episodes; ``safety_stops`` a count)."""

    value: float
    force_rmse_z: float
    force_mae_z: float
    safety_stops: int
    tank_below_eps_s: float
    episodes: int

    def attrs(self) -> dict[str, float | int]:
        """The components as Optuna user attributes."""
        return {
            "force_rmse_z": self.force_rmse_z,
            "force_mae_z": self.force_mae_z,
            "safety_stops": self.safety_stops,
            "tank_below_eps_s": self.tank_below_eps_s,
            "episodes": self.episodes,
        }


def score_trial(
    rows: Sequence[Mapping[str, Any]], objective: str, stop_penalty: float, tank_penalty: float
) -> TrialScore:
    """The objective of a trial from its episode rows (every row must have status ok).

    Raises:
        ConfigError: no rows, or an unknown objective.
        ValueError: a row whose status is not ok (its error in the message).
    """
    check_objective(objective)
    if not rows:
        raise ConfigError("tune: a trial without episodes has no objective")
    for row in rows:
        if row.get("status") != "ok":
            raise ValueError(f"episode seed {row.get('seed')}: {row.get('status')}: {row.get('error')}")
    comps = [episode_components(r) for r in rows]
    n = len(comps)
    rmse = sum(c["force_rmse_z"] for c in comps) / n
    mae = sum(c["force_mae_z"] for c in comps) / n
    stops = sum(c["safety_stop"] for c in comps)
    tank = sum(c["tank_below_eps_s"] for c in comps) / n
    error = {"penalized_rmse": rmse, "force_rmse_z": rmse, "penalized_mae": mae, "force_mae_z": mae}[objective]
    value = error
    if objective.startswith("penalized_"):
        value = error + stop_penalty * stops / n + tank_penalty * tank
    return TrialScore(float(value), float(rmse), float(mae), int(stops), float(tank), n)
