"""A tune's configuration, its seeds (training and held-out, disjoint) and the check of a study folder.

Seeds: trial episodes use the training seeds ``TRAIN_SEED_BASE + i`` (``i < seeds``); the final comparison
uses the held-out seeds ``HELDOUT_SEED_BASE + i`` (``i < held_out``), the evaluation seeds of
``vicbench train`` too. The two ranges never meet (``MAX_SEEDS`` apart), and both are far from the seeds
0, 1, 2, ... of the shipped suites. For the ``random`` condition a seed draws the episode's whole disturbance
program, so the tuned policy is judged on programs it never saw.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from vicbench.benchmark.suite import DEFAULT_ENV_IDS, MAX_SEEDS, PolicySpec, SuiteConfig
from vicbench.errors import ConfigError
from vicbench.io_atomic import json_copy
from vicbench.tuning.objective import DEFAULT_OBJECTIVE, DEFAULT_STOP_PENALTY, DEFAULT_TANK_PENALTY, check_objective
from vicbench.tuning.space import SearchSpace, search_space

__all__ = [
    "HELDOUT_SEED_BASE",
    "RESULT_NEUTRAL",
    "TRAIN_SEED_BASE",
    "TuneConfig",
    "tune_differences",
]

TRAIN_SEED_BASE: int = 2_000_000
"""Training seeds are ``TRAIN_SEED_BASE + i``."""
HELDOUT_SEED_BASE: int = 1_000_000
"""Held-out seeds are ``HELDOUT_SEED_BASE + i`` (``vicbench train``'s evaluation seeds)."""
assert HELDOUT_SEED_BASE + MAX_SEEDS <= TRAIN_SEED_BASE

RESULT_NEUTRAL: tuple[str, ...] = ("trials", "workers", "backend", "address", "progress")
"""Options that may change between runs on one study folder (``--trials`` more extends a finished tune)."""


def _int(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(f"{name}: expected an integer in [{low}, {high}], got {value!r}")
    return value


def _nonneg(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ConfigError(f"{name}: expected a finite number >= 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class TuneConfig:
    """Everything that decides a tune's results (a study folder holds exactly one).

    Attributes:
        policy: policy name (built-in, import path or entry point) declaring tunable parameters.
        condition: condition of the training episodes (``random``, ``disturbed``, ``nominal``, ...).
        seeds: training seeds per trial (``TRAIN_SEED_BASE + i``).
        params: the searched parameter names (empty: the policy's defaults).
        policy_params: fixed factory parameters under the searched ones (e.g. ``{solver: exact}``).
        objective: one of :data:`~vicbench.tuning.objective.OBJECTIVES`.
        stop_penalty: objective per safety stop [N].
        tank_penalty: objective per second with the tank below eps [N/s].
        decision_every: control ticks per decision, in training and held-out episodes alike.
        episode_seconds: cap on episode length [s] (``None``: the whole task), same in both.
        held_out: held-out seeds per condition in the final comparison (``HELDOUT_SEED_BASE + i``).
        sampler_seed: seed of the TPE sampler.
        startup_trials: random trials before TPE models the results (after the baseline trial).
    """

    policy: str = "OS"
    condition: str = "random"
    seeds: int = 4
    params: tuple[str, ...] = ()
    policy_params: dict[str, Any] = field(default_factory=dict)
    objective: str = DEFAULT_OBJECTIVE
    stop_penalty: float = DEFAULT_STOP_PENALTY
    tank_penalty: float = DEFAULT_TANK_PENALTY
    decision_every: int = 20
    episode_seconds: float | None = None
    held_out: int = 5
    sampler_seed: int = 0
    startup_trials: int = 4

    def __post_init__(self) -> None:
        if not isinstance(self.policy, str) or not self.policy:
            raise ConfigError(f"--policy: expected a policy name, got {self.policy!r}")
        if self.condition not in DEFAULT_ENV_IDS:
            raise ConfigError(f"--condition: {self.condition!r} is not one of {', '.join(DEFAULT_ENV_IDS)}")
        _int("--seeds", self.seeds, 1, MAX_SEEDS)
        _int("--held-out", self.held_out, 0, MAX_SEEDS)
        _int("--decision-every", self.decision_every, 1, 100_000)
        _int("--sampler-seed", self.sampler_seed, 0, 2**31 - 1)
        _int("--startup-trials", self.startup_trials, 0, 10_000)
        if self.episode_seconds is not None:
            s = self.episode_seconds
            if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s) or s <= 0:
                raise ConfigError(f"--episode-seconds: expected a finite number > 0, got {s!r}")
            object.__setattr__(self, "episode_seconds", float(s))
        check_objective(self.objective)
        object.__setattr__(self, "stop_penalty", _nonneg("--stop-penalty", self.stop_penalty))
        object.__setattr__(self, "tank_penalty", _nonneg("--tank-penalty", self.tank_penalty))
        if isinstance(self.params, str):
            raise ConfigError(f"--params: expected a list of names, got {self.params!r}")
        object.__setattr__(self, "params", tuple(self.params))
        if not isinstance(self.policy_params, Mapping):
            raise ConfigError(f"--policy-param: expected a mapping, got {self.policy_params!r}")
        object.__setattr__(self, "policy_params", json_copy("--policy-param", self.policy_params))
        clash = sorted({p.key for p in self.space.parameters} & set(self.policy_params))
        if clash:
            raise ConfigError(f"--policy-param: {clash} are searched (--params); do not also fix them")

    @property
    def space(self) -> SearchSpace:
        """The search space (the policy's declaration, the names searched)."""
        return search_space(self.policy, self.params or None)

    @property
    def train_seeds(self) -> tuple[int, ...]:
        """The training seeds."""
        return tuple(TRAIN_SEED_BASE + i for i in range(self.seeds))

    @property
    def heldout_seeds(self) -> tuple[int, ...]:
        """The held-out seeds."""
        return tuple(HELDOUT_SEED_BASE + i for i in range(self.held_out))

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """``gym.make`` keyword arguments of every episode (training and held-out)."""
        out: dict[str, Any] = {"decision_every": self.decision_every}
        if self.episode_seconds is not None:
            out["max_episode_seconds"] = self.episode_seconds
        return out

    def trial_suite(self, params: Mapping[str, Any], workers: int = 1) -> SuiteConfig:
        """The small suite one trial runs: the policy with ``params`` on every training seed of the condition."""
        return SuiteConfig(
            name="tune-trial",
            description=f"vicbench tune trial: {self.policy} on training seeds of {self.condition}",
            policies=(PolicySpec(self.policy, dict(params)),),
            conditions=(self.condition,),
            seeds=self.train_seeds,
            env_kwargs=self.env_kwargs,
            workers=workers,
            figures=False,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON form (what ``tune.json`` records), with the searched names resolved."""
        return {
            "policy": self.policy,
            "condition": self.condition,
            "seeds": self.seeds,
            "train_seeds": [self.train_seeds[0], self.train_seeds[-1]],
            "params": list(self.space.tuned),
            "space": self.space.to_list(),
            "policy_params": dict(self.policy_params),
            "objective": self.objective,
            "stop_penalty": self.stop_penalty,
            "tank_penalty": self.tank_penalty,
            "decision_every": self.decision_every,
            "episode_seconds": self.episode_seconds,
            "held_out": self.held_out,
            "sampler_seed": self.sampler_seed,
            "startup_trials": self.startup_trials,
        }


def _short(value: Any) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= 100 else text[:97] + "..."


def tune_differences(stored: Mapping[str, Any], current: Mapping[str, Any]) -> list[str]:
    """One line per differing key of two :meth:`TuneConfig.to_dict` documents (plus ``inputs``)."""
    diffs = []
    for key in sorted(set(stored) | set(current)):
        if stored.get(key) != current.get(key):
            diffs.append(f"{key}: {_short(stored.get(key))} in the folder, {_short(current.get(key))} now")
    return diffs
