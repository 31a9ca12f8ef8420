"""The configuration of one ``vicbench train`` run: a frozen dataclass, saved with every checkpoint and model."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from vicbench.errors import ConfigError
from vicbench.rl.reward import RLRewardWeights

__all__ = ["ALGOS", "EVAL_SEED_BASE", "TrainConfig"]

ALGOS: tuple[str, ...] = ("sac", "ppo", "td3")
"""Algorithms ``vicbench train`` runs (stable-baselines3 classes SAC, PPO, TD3)."""

EVAL_SEED_BASE: int = 1_000_000
"""Evaluation episodes use seeds ``EVAL_SEED_BASE + i``, never seen in training (training seeds are small)."""


def _int(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(f"train.{name}: expected an integer in [{low}, {high}], got {value!r}")
    return value


@dataclass(frozen=True)
class TrainConfig:
    """Everything that defines a training run (a resumed run must have the same config).

    Attributes:
        algo: one of :data:`ALGOS`.
        condition: training condition (``nominal``, ``disturbed``, ``random``).
        steps: total environment decisions (transitions) to train for.
        seed: seed of the algorithm and of the training environments (env i gets ``seed + i``).
        envs: parallel environment processes (1: in-process).
        decision_every: control ticks per decision.
        episode_seconds: training episode length cap in s (None: the full task).
        eval_every: decisions between evaluations (0: only at the end).
        eval_episodes: evaluation episodes per condition (seeds ``EVAL_SEED_BASE + i``).
        eval_conditions: conditions evaluated (default: the training condition).
        eval_seconds: evaluation episode length cap in s (None: the full task).
        checkpoint_every: decisions between checkpoints (0: only at the end).
        net_arch: hidden layer sizes of the actor and critic networks.
        learning_starts: transitions collected before the first update (off-policy algorithms).
        reward: reward weights (:class:`RLRewardWeights`).
    """

    algo: str = "sac"
    condition: str = "random"
    steps: int = 10_000
    seed: int = 0
    envs: int = 1
    decision_every: int = 20
    episode_seconds: float | None = None
    eval_every: int = 0
    eval_episodes: int = 1
    eval_conditions: tuple[str, ...] = ()
    eval_seconds: float | None = None
    checkpoint_every: int = 0
    net_arch: tuple[int, ...] = (128, 128)
    learning_starts: int = 1000
    reward: RLRewardWeights = field(default_factory=RLRewardWeights)

    def __post_init__(self) -> None:
        from vicbench.rl.wrappers import RL_CONDITIONS

        algo = str(self.algo).lower()
        if algo not in ALGOS:
            raise ConfigError(f"train.algo: expected one of {ALGOS}, got {self.algo!r}")
        object.__setattr__(self, "algo", algo)
        if self.condition not in RL_CONDITIONS:
            raise ConfigError(f"train.condition: expected one of {sorted(RL_CONDITIONS)}, got {self.condition!r}")
        _int("steps", self.steps, 1, 10**9)
        _int("seed", self.seed, 0, 2**31 - 1)
        _int("envs", self.envs, 1, 64)
        _int("decision_every", self.decision_every, 1, 1000)
        _int("eval_every", self.eval_every, 0, 10**9)
        _int("eval_episodes", self.eval_episodes, 0, 1000)
        _int("checkpoint_every", self.checkpoint_every, 0, 10**9)
        _int("learning_starts", self.learning_starts, 0, 10**9)
        for name in ("episode_seconds", "eval_seconds"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < v <= 3600.0):
                raise ConfigError(f"train.{name}: expected seconds in (0, 3600] or None, got {v!r}")
        conds = tuple(self.eval_conditions) or (self.condition,)
        for c in conds:
            if c not in RL_CONDITIONS:
                raise ConfigError(f"train.eval_conditions: {c!r} is not one of {sorted(RL_CONDITIONS)}")
        object.__setattr__(self, "eval_conditions", conds)
        arch = tuple(self.net_arch)
        if not arch or any(isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 4096 for n in arch):
            raise ConfigError(f"train.net_arch: expected layer sizes in [1, 4096], got {self.net_arch!r}")
        object.__setattr__(self, "net_arch", arch)
        if not isinstance(self.reward, RLRewardWeights):
            raise ConfigError(f"train.reward: expected RLRewardWeights, got {type(self.reward).__name__}")

    def env_kwargs(self, episode_seconds: float | None) -> dict[str, Any]:
        """``make_rl_env`` keyword arguments (besides the condition)."""
        kw: dict[str, Any] = {"decision_every": self.decision_every, "reward": self.reward}
        if episode_seconds is not None:
            kw["max_episode_seconds"] = float(episode_seconds)
        return kw

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (read back by :func:`~vicbench.config_loading.from_mapping`)."""
        d = dataclasses.asdict(self)
        d["eval_conditions"] = list(self.eval_conditions)
        d["net_arch"] = list(self.net_arch)
        return d
