"""The table-cleaning task as a dm_control environment: a ``Physics`` and a ``Task`` in a ``control.Environment``.

``load_dm_control("disturbed", seed=0)`` returns a
:class:`dm_control.rl.control.Environment` whose

* physics is a :class:`TableCleaningPhysics`, a :class:`dm_control.mujoco.Physics`
  over the plant's own ``MjModel`` and ``MjData`` (the same objects, not a copy:
  ``physics.model.ptr is env.loop.plant.model``), so dm_control's named
  indexing, rendering and divergence checks see the simulation as it runs;
  one physics step is one 1 kHz control tick (controller, then ``mj_step``),
  so ``n_sub_steps = decision_every`` and ``control_timestep()`` is the
  decision period;
* task is a :class:`TableCleaningTask` that runs the Gymnasium environment's
  own decision code (:meth:`TableCleaningEnv.begin_decision` in ``before_step``,
  :meth:`TableCleaningEnv.run_ticks` in ``physics.step``,
  :meth:`TableCleaningEnv.end_decision` in ``after_step``): there is one copy of
  the step.

Episodes follow dm_control's conventions: the task draws each episode's seed
from its ``random`` (a :class:`numpy.random.RandomState` built from ``seed``,
as dm_control suite tasks do) and reports it as ``task.episode_seed``, so that
episode equals the Gymnasium episode ``reset(seed=task.episode_seed)`` bit for
bit; a safety stop or the task's end gives discount 0, a cut by
``max_episode_seconds`` ends the episode with discount 1 (a time limit).
Observations are the Gymnasium env's Dict (an ``OrderedDict`` of float64
arrays), the action is the stiffness k in N/m within ``[k_min, k_max]``.
"""

from __future__ import annotations

import collections
from typing import Any

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_env import specs

from vicbench.envs.interface import env_ids, observation_keys
from vicbench.envs.table_cleaning import Decision, TableCleaningEnv
from vicbench.errors import ConfigError

__all__ = ["TableCleaningPhysics", "TableCleaningTask", "load_dm_control"]


class TableCleaningPhysics(dm_mujoco.Physics):
    """dm_control physics over the plant's ``MjData``; :meth:`step` runs the env's control ticks."""

    _env: TableCleaningEnv
    _decision: Decision | None

    @classmethod
    def from_env(cls, env: TableCleaningEnv) -> TableCleaningPhysics:
        """The physics of ``env``'s plant (shares its ``MjModel`` and ``MjData``)."""
        physics = cls(wrapper.MjData(env.loop.plant.data))
        physics._env = env
        physics._decision = None
        return physics

    def begin(self, decision: Decision) -> None:
        """Hold ``decision`` for the ticks of the next :meth:`step`."""
        self._decision = decision

    def step(self, nstep: int = 1) -> None:
        """``nstep`` control ticks of the current decision (fewer if the episode stops or ends)."""
        if self._decision is None:
            raise ConfigError("TableCleaningPhysics.step: no decision; step the environment, not its physics")
        with self.check_invalid_state():
            self._env.run_ticks(self._decision, nstep)


class TableCleaningTask(control.Task):
    """The table-cleaning task for a :class:`TableCleaningPhysics`; ``random`` seeds the episodes."""

    def __init__(self, env: TableCleaningEnv, random: int | np.random.RandomState | None = None) -> None:
        self.env = env
        self._random = random if isinstance(random, np.random.RandomState) else np.random.RandomState(random)
        self.episode_seed: int | None = None
        self._decision: Decision | None = None
        self._last: tuple[dict[str, np.ndarray], float, bool, bool] | None = None
        self._observation: dict[str, np.ndarray] = {}
        spaces = env.observation_space  # the env's own bounds (observation_bounds), in the declared order
        self._observation_spec = collections.OrderedDict(
            (key, _array_spec(key, spaces[key].shape, spaces[key].low, spaces[key].high)) for key in observation_keys()
        )
        space = env.action_space
        self._action_spec = specs.BoundedArray(space.shape, np.float64, space.low, space.high, name="stiffness")

    @property
    def random(self) -> np.random.RandomState:
        """The task's random state (episode seeds are drawn from it)."""
        return self._random

    def initialize_episode(self, physics: TableCleaningPhysics) -> None:
        self.episode_seed = int(self._random.randint(0, 2**31 - 1))
        obs, _ = self.env.reset(seed=self.episode_seed)
        self._observation = obs
        self._last = None

    def before_step(self, action: np.ndarray, physics: TableCleaningPhysics) -> None:
        self._decision = self.env.begin_decision(action)
        physics.begin(self._decision)

    def after_step(self, physics: TableCleaningPhysics) -> None:
        if self._decision is None:  # pragma: no cover - dm_control always calls before_step first
            raise ConfigError("TableCleaningTask.after_step: no decision was begun")
        obs, reward, terminated, truncated, _ = self.env.end_decision(self._decision)
        self._decision = None
        self._observation = obs
        self._last = (obs, reward, terminated, truncated)

    def action_spec(self, physics: TableCleaningPhysics) -> specs.BoundedArray:
        return self._action_spec

    def observation_spec(self, physics: TableCleaningPhysics) -> collections.OrderedDict[str, specs.Array]:
        return self._observation_spec

    def get_observation(self, physics: TableCleaningPhysics) -> collections.OrderedDict[str, np.ndarray]:
        return collections.OrderedDict((key, self._observation[key]) for key in self._observation_spec)

    def get_reward(self, physics: TableCleaningPhysics) -> float:
        return 0.0 if self._last is None else self._last[1]

    def get_termination(self, physics: TableCleaningPhysics) -> float | None:
        if self._last is None:
            return None
        _, _, terminated, truncated = self._last
        if terminated:
            return 0.0
        if truncated:
            return 1.0
        return None


def _array_spec(name: str, shape: tuple[int, ...], low: np.ndarray, high: np.ndarray) -> specs.Array:
    if np.all(np.isfinite(low)) and np.all(np.isfinite(high)):
        return specs.BoundedArray(shape, np.float64, low, high, name=name)
    return specs.Array(shape, np.float64, name=name)


def load_dm_control(condition: str, seed: int | None = None, **env_kwargs: Any) -> control.Environment:
    """The task as a ``dm_control.rl.control.Environment``.

    Args:
        condition: ``"nominal"`` or ``"disturbed"`` (the two registered environments).
        seed: seeds the task's random state, from which every episode's seed is drawn.
        **env_kwargs: the keyword arguments of the Gymnasium environment (``reference``, ``disturbances``,
            ``params``, ``decision_every``, ``max_episode_seconds``, ...).
    """
    if condition not in env_ids():
        raise ConfigError(f"condition: expected one of {list(env_ids())}, got {condition!r}")
    if "render_mode" in env_kwargs:
        raise ConfigError("render_mode: dm_control renders through physics.render(); do not pass render_mode")
    env = TableCleaningEnv(condition=condition, **env_kwargs)
    physics = TableCleaningPhysics.from_env(env)
    task = TableCleaningTask(env, random=seed)
    return control.Environment(physics, task, n_sub_steps=env.params.decision_every)
