"""Trained stable-baselines3 models as vicbench stiffness policies: built-in names ``"SB3"``
(:func:`load_sb3_policy`) and ``"RL"`` (:class:`TrainedPolicy`), entry points of
:data:`vicbench.policies.registry.BUILTIN_POLICIES`."""

from __future__ import annotations

import importlib
import importlib.resources
from pathlib import Path
from typing import Any

import numpy as np

from vicbench.errors import ConfigError, PolicyError
from vicbench.policies.env_access import action_bounds
from vicbench.policies.protocol import Observation, StiffnessPolicyBase
from vicbench.policies.registry import SB3_PICKLE_WARNING
from vicbench.rl.wrappers import residual_stiffness, residual_vector, rl_observation_vector

ALGORITHMS = ("PPO", "SAC", "TD3", "A2C", "DDPG")


class SB3Policy(StiffnessPolicyBase):
    """Runs ``model.predict`` on the scaled observation and maps the action to stiffness.

    Args:
        env: the environment (its action bounds define the mapping from [-1, 1]).
        path: the model file saved by stable-baselines3 (``model.save(path)``).
        algo: the algorithm class that saved it, one of :data:`ALGORITHMS`.
        deterministic: use the mean action (no exploration noise).

    The model must have been trained on :func:`vicbench.rl.make_rl_env` (same
    observation scaling). Run it with the ``decision_every`` it was trained at.
    """

    name = "SB3"

    def __init__(self, env: Any, path: str | Path, algo: str = "PPO", deterministic: bool = True) -> None:
        if algo not in ALGORITHMS:
            raise ConfigError(f"algo: expected one of {ALGORITHMS}, got {algo!r}")
        try:
            sb3 = importlib.import_module("stable_baselines3")
        except ImportError as exc:
            raise ConfigError('SB3 policy: stable-baselines3 is not installed: pip install "vicbench[rl]"') from exc
        p = Path(path)
        if not p.is_file() and not p.with_suffix(".zip").is_file():
            raise ConfigError(f"path: no stable-baselines3 model at {p}")
        try:
            self.model = getattr(sb3, algo).load(str(p), device="cpu")
        except Exception as exc:  # sb3 raises TypeError, KeyError, ValueError... for a file of another algorithm
            raise ConfigError(
                f"path: {str(p)!r} cannot be loaded as a stable-baselines3 {algo} model "
                f"({type(exc).__name__}: {exc}); was it saved by another algorithm (algo=...)?"
            ) from exc
        self.deterministic = bool(deterministic)
        self._low, self._high = action_bounds(env)

    def act(self, obs: Observation) -> np.ndarray:
        action, _ = self.model.predict(rl_observation_vector(obs), deterministic=self.deterministic)
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(3), -1.0, 1.0)
        return self._low + 0.5 * (a + 1.0) * (self._high - self._low)


def load_sb3_policy(env: Any, **params: Any) -> SB3Policy:
    """``SB3``: a trained stable-baselines3 model as an :class:`SB3Policy`, with the model file checked first.

    Loading runs pickled code by design (see :data:`~vicbench.policies.registry.SB3_PICKLE_WARNING`): only the
    file the user names in ``path`` is loaded, exactly (no ``.zip`` appended, no search).
    """
    path = params.get("path")
    if not isinstance(path, (str, Path)) or not str(path):
        raise ConfigError(f"policy 'SB3': params.path must name the model file to load ({SB3_PICKLE_WARNING})")
    p = Path(path).expanduser()
    if not p.is_file():
        raise ConfigError(
            f"policy 'SB3': no stable-baselines3 model at {str(p)!r}: not an existing file (it is loaded exactly "
            f"as named; {SB3_PICKLE_WARNING})"
        )
    try:
        return SB3Policy(env, **{**params, "path": str(p.resolve())})
    except ConfigError as exc:
        raise ConfigError(f"policy 'SB3': {exc} ({SB3_PICKLE_WARNING})") from exc
    except TypeError:
        raise
    except Exception as exc:
        raise PolicyError(
            f"policy 'SB3': loading {str(p)!r} failed ({type(exc).__name__}: {exc}); {SB3_PICKLE_WARNING}"
        ) from exc


SHIPPED_MODEL: str = "rl_policy.zip"
"""The trained policy shipped in ``vicbench/data`` (with its ``rl_policy.json``), built-in name ``"RL"``."""


SHIPPED_RESIDUAL_MODEL: str = "rl_residual_policy.zip"
"""The trained residual policy on top of OS shipped in ``vicbench/data``, built-in name ``"RL-residual"``."""


def shipped_model_path(name: str = SHIPPED_MODEL) -> Path:
    """Path of a shipped model file (it may be missing in a source tree without the data file)."""
    return Path(str(importlib.resources.files("vicbench.data") / name))


class TrainedPolicy(StiffnessPolicyBase):
    """A ``vicbench train`` model as a stiffness policy (built-in name ``"RL"``: the shipped model).

    Args:
        env: the environment; its decision period must divide the model's
            (the policy holds each action for ``model decision_every / env decision_every``
            decisions, so it decides at the rate it was trained at).
        path: the ``model.zip`` written by ``vicbench train`` (its ``model.json`` next to it);
            default the shipped :data:`SHIPPED_MODEL`.
        deterministic: use the mean action.

    Raises:
        ConfigError: missing files, a model trained with other observation scales, or an
            incompatible decision period.
    """

    name = "RL"

    def __init__(self, env: Any, path: str | Path | None = None, deterministic: bool = True) -> None:
        from vicbench.rl.train import load_model_config
        from vicbench.rl.wrappers import OBS_SCALES

        p = shipped_model_path() if path is None else Path(path)
        if not p.is_file():
            raise ConfigError(f"RL: no model at {str(p)!r} (train one with `vicbench train`)")
        from vicbench.config_loading import from_mapping
        from vicbench.rl.config import TrainConfig

        meta = load_model_config(p)
        if meta.get("obs_scales") != OBS_SCALES:
            raise ConfigError(f"RL: {str(p)!r} was trained with other observation scales than this vicbench's")
        if meta.get("algo") not in ALGORITHMS:
            algo = meta.get("algo")
            raise ConfigError(f"RL: {str(p)!r}: model.json 'algo' must be one of {ALGORITHMS}, got {algo!r}")
        try:
            train_config = from_mapping(TrainConfig, meta["train_config"], "train_config")
        except (ConfigError, TypeError, ValueError, AttributeError) as exc:
            raise ConfigError(f"RL: {str(p)!r}: model.json 'train_config' is not valid ({exc})") from exc
        trained = train_config.decision_every
        params = getattr(getattr(env, "unwrapped", env), "params", None)
        here = int(getattr(params, "decision_every", 1))
        if trained % here:
            raise ConfigError(
                f"RL: the model decides every {trained} ticks; the env's decision_every = {here} must divide it"
            )
        self.hold = trained // here
        self.meta = meta
        self._inner = SB3Policy(env, p, algo=str(meta["algo"]), deterministic=deterministic)
        self._count = 0
        self._k = np.zeros(3)
        cfg = meta["train_config"]
        self.residual: str | None = cfg.get("residual")
        self._base: Any = None
        if self.residual is not None:
            from vicbench.policies import make_policy

            # the base policy as it ran in training: this env's QP parameters, the model's decision period
            view = _DecisionView(env, float(getattr(env.unwrapped, "control_dt", 0.0)) * self.hold)
            self._base = make_policy(self.residual, view)
            self._scale = float(cfg.get("residual_scale", 400.0))
            self._low, self._high = action_bounds(env)

    def reset(self, seed: int | None = None) -> None:
        """Start a new decision cycle."""
        self._count = 0
        if self._base is not None:
            self._base.reset(seed=seed)

    def act(self, obs: Observation) -> np.ndarray:
        """The model's stiffness, recomputed every ``hold`` calls and held in between."""
        if self._count % self.hold == 0:
            if self._base is None:
                self._k = self._inner.act(obs)
            else:
                k_base = np.asarray(self._base.act(obs), dtype=np.float64)
                action, _ = self._inner.model.predict(
                    residual_vector(obs, k_base), deterministic=self._inner.deterministic
                )
                self._k = residual_stiffness(k_base, action, self._scale, self._low, self._high)
        self._count += 1
        return self._k.copy()


class TrainedResidualPolicy(TrainedPolicy):
    """The shipped residual model (``vicbench train --residual OS``) as a stiffness policy: built-in name
    ``"RL-residual"``; ``path`` loads another residual ``model.zip`` (one without a residual base is refused)."""

    name = "RL-residual"

    def __init__(self, env: Any, path: str | Path | None = None, deterministic: bool = True) -> None:
        super().__init__(env, shipped_model_path(SHIPPED_RESIDUAL_MODEL) if path is None else path, deterministic)
        if self.residual is None:
            where = shipped_model_path(SHIPPED_RESIDUAL_MODEL) if path is None else path
            raise ConfigError(f"RL-residual: {str(where)!r} is not a residual model (train one with --residual OS)")


class _DecisionView:
    """An environment seen at another decision period: its ``params`` and ``action_space``, ``control_dt`` replaced.

    A residual model's base policy (OS) ran at the model's decision period in training; in a benchmark env
    that decides more often it must solve the same QP (its ``h`` is the decision period).
    """

    def __init__(self, env: Any, control_dt: float) -> None:
        self.params = env.unwrapped.params
        self.action_space = env.unwrapped.action_space
        self.control_dt = control_dt

    @property
    def unwrapped(self) -> _DecisionView:
        return self
