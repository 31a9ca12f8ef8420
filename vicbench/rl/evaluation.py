"""Evaluation of a trained model on held-out seeds: the benchmark's metrics per episode."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from vicbench.metrics import compute_metrics

__all__ = ["EVAL_COLUMNS", "evaluate", "summarize"]

EVAL_COLUMNS: tuple[str, ...] = (
    "steps",
    "hours",
    "condition",
    "seed",
    "return",
    "force_rmse_z",
    "success",
    "safety_stop",
    "tank_below_eps_steps",
    "tank_min",
    "completed_fraction",
)
"""Columns of ``evaluations.csv``: one row per evaluation episode (``hours``: simulated robot time trained on)."""


def evaluate(
    predict: Callable[[np.ndarray], np.ndarray],
    make_env: Callable[[str], Any],
    conditions: Sequence[str],
    seeds: Sequence[int],
) -> list[dict[str, Any]]:
    """Run ``predict`` (flat scaled observation -> action in [-1, 1]^3) on every condition x seed.

    ``make_env(condition)`` builds the RL env (:func:`vicbench.rl.make_rl_env`).
    ``success`` is the benchmark's metric (ran to its end, no safety stop, 80 % of the strokes tracked).
    """
    rows: list[dict[str, Any]] = []
    for condition in conditions:
        env = make_env(condition)
        try:
            for seed in seeds:
                obs, _ = env.reset(seed=int(seed))
                total = 0.0
                while True:
                    obs, reward, terminated, truncated, _ = env.step(predict(obs))
                    total += float(reward)
                    if terminated or truncated:
                        break
                m = compute_metrics(env.unwrapped.episode_record())
                stop = bool(m["safety_stop"])
                rows.append(
                    {
                        "condition": condition,
                        "seed": int(seed),
                        "return": total,
                        "force_rmse_z": float(m["force_rmse_z"]),
                        "success": bool(m["success"]),
                        "safety_stop": stop,
                        "tank_below_eps_steps": int(m["tank_below_eps_steps"]),
                        "tank_min": float(m["tank_min"]),
                        "completed_fraction": float(m["completed_fraction"]),
                    }
                )
        finally:
            env.close()
    return rows


def summarize(rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Mean force RMSE (over episodes where it is defined), success rate and safety stops of ``rows``."""
    rmse = [r["force_rmse_z"] for r in rows if not math.isnan(r["force_rmse_z"])]
    n = max(len(rows), 1)
    return {
        "force_rmse_z": float(np.mean(rmse)) if rmse else math.nan,
        "success_rate": sum(bool(r["success"]) for r in rows) / n,
        "safety_stops": float(sum(bool(r["safety_stop"]) for r in rows)),
        "return": float(np.mean([r["return"] for r in rows])) if rows else math.nan,
    }
