"""Running one episode: make the env and the policy, loop, compute the metrics, build the row.

This is the unit of work of the runner, executed in-process (``workers=1``)
or in a worker process. Failures are data, not crashes: a policy that raises
or returns a bad action (or calls ``sys.exit``) gives ``status="policy_error"``, any other failure
``status="env_error"``, each with a one-line ``error`` (and the traceback in
the episode's JSON file). ``KeyboardInterrupt`` is never swallowed.
"""

from __future__ import annotations

import dataclasses
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vicbench.benchmark.environments import make_env
from vicbench.benchmark.episode_task import EpisodeTask
from vicbench.benchmark.schema import EPISODE_COLUMNS, STAT_PREFIX
from vicbench.episode_record import EpisodeRecord
from vicbench.errors import VicbenchError
from vicbench.metrics import METRICS, compute_metrics, window_metrics
from vicbench.policies import CheckedPolicy, PolicyError, make_policy
from vicbench.policies.env_access import action_bounds

__all__ = ["EpisodeOutcome", "empty_row", "run_episode"]


@dataclass
class EpisodeOutcome:
    """What one episode produced.

    Attributes:
        task: the task run.
        row: the ``episodes.csv`` row (every column of :data:`EPISODE_COLUMNS`, plus ``stat_*``).
        record: the episode record (``None`` unless status is ok).
        windows: per disturbance window metrics.
        traceback: formatted traceback of a failure ("" when ok).
    """

    task: EpisodeTask
    row: dict[str, Any]
    record: EpisodeRecord | None = None
    windows: list[dict[str, Any]] = field(default_factory=list)
    traceback: str = ""


def empty_row(task: EpisodeTask) -> dict[str, Any]:
    """A row for ``task`` with identification filled in and every metric undefined."""
    row: dict[str, Any] = {c.name: None for c in EPISODE_COLUMNS}
    for m in METRICS:
        row[m.name] = "" if m.kind == "str" else float("nan") if m.kind == "float" else None
    row.update(
        policy=task.policy.label,
        condition=task.condition,
        seed=task.seed,
        status="ok",
        error="",
        policy_name=task.policy.name,
        env_id=task.env_id,
        decisions=0,
        wall_s=float("nan"),
        ticks_per_s=float("nan"),
    )
    return row


def _task_meta(task: EpisodeTask) -> dict[str, Any]:
    return {
        "policy": task.policy.label,
        "policy_name": task.policy.name,
        "policy_params": task.policy.params,
        "condition": task.condition,
        "seed": task.seed,
        "env_id": task.env_id,
        "env_kwargs": task.env_kwargs,
    }


def _one_line(exc: BaseException) -> str:
    msg = " ".join(str(exc).split())
    if isinstance(exc, VicbenchError):
        return msg or type(exc).__name__
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def run_episode(task: EpisodeTask) -> EpisodeOutcome:
    """Run ``task`` to its end and return its :class:`EpisodeOutcome` (never raises except on interrupt).

    Sequence: ``env = gym.make(env_id, **env_kwargs)``;
    ``policy = make_policy(name, env, **params)``; ``obs, info = env.reset(seed=seed)``;
    ``policy.reset(seed)``; ``env.step(policy.act(obs))`` until terminated or
    truncated; ``record = env.unwrapped.episode_record()``; metrics.
    """
    row = empty_row(task)
    outcome = EpisodeOutcome(task, row)
    t_start = time.perf_counter()
    env = None
    loop_s = float("nan")
    try:
        env = make_env(task.env_id, **task.env_kwargs)
        low, high = action_bounds(env)
        try:
            raw_policy = make_policy(task.policy.name, env, **task.policy.params)
        except PolicyError:
            raise
        except VicbenchError as exc:
            raise PolicyError(str(exc)) from exc
        except SystemExit as exc:
            raise PolicyError(f"policy {task.policy.name!r}: construction called sys.exit({exc.code!r})") from exc
        policy = CheckedPolicy(raw_policy, low, high, task.policy.label)
        t_loop = time.perf_counter()
        obs, _info = env.reset(seed=task.seed)
        policy.reset(seed=task.seed)
        decisions = 0
        while True:
            try:
                action = policy.act(obs)
            except SystemExit as exc:  # a plug-in must not end the run: this episode fails, the rest goes on
                raise PolicyError(f"act() called sys.exit({exc.code!r}) at decision {decisions + 1}") from exc
            obs, _reward, terminated, truncated, _info = env.step(action)
            decisions += 1
            row["decisions"] = decisions
            if terminated or truncated:
                break
            if task.max_decisions is not None and decisions >= task.max_decisions:
                raise VicbenchError(f"episode did not end within max_decisions = {task.max_decisions}")
        loop_s = time.perf_counter() - t_loop
        get_record = getattr(env.unwrapped, "episode_record", None)
        if not callable(get_record):
            raise VicbenchError(f"{type(env.unwrapped).__name__} has no episode_record() method")
        record = get_record()
        if not isinstance(record, EpisodeRecord):
            raise VicbenchError(f"episode_record() returned {type(record).__name__}, expected EpisodeRecord")
        record = dataclasses.replace(record, meta={**record.meta, **_task_meta(task)})
        metrics = compute_metrics(record)
        windows = window_metrics(record)
        stats: dict[str, float] = {}
        for key, value in policy.episode_stats().items():
            try:
                stats[f"{STAT_PREFIX}{key}"] = float(value)
            except (TypeError, ValueError):
                continue
        row.update(metrics)
        row.update(stats)
        outcome.record = record
        outcome.windows = windows
    except PolicyError as exc:
        row["status"], row["error"] = "policy_error", _one_line(exc)
        outcome.traceback = traceback.format_exc()
    except Exception as exc:
        row["status"], row["error"] = "env_error", _one_line(exc)
        outcome.traceback = traceback.format_exc()
    finally:
        if env is not None:
            try:
                env.close()
            except Exception:
                pass
    row["wall_s"] = time.perf_counter() - t_start
    steps = row.get("steps")
    if row["status"] == "ok" and isinstance(steps, int) and loop_s > 0:
        row["ticks_per_s"] = steps / loop_s
    if row["status"] != "ok":
        outcome.record = None
    for key, value in list(row.items()):
        if isinstance(value, np.generic):
            row[key] = value.item()
    return outcome
