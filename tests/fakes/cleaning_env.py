"""A tiny stand-in for the table-cleaning environments, with the same contract, and its own checks.

The benchmark, policy and CLI tests run against it instead of the MuJoCo
environments. The model is quasi-static and cheap: the pad sits where the
impedance spring balances a stiff table (``k_env``), friction drags it behind
the reference along x (with a stick-slip sawtooth when pressing hard), a
disturbed variant lifts the table; exceeding ``F_max`` is a safety stop. The
force readings carry seeded noise, so determinism tests are meaningful.

Env ids are given as ``"fakes.cleaning_env:<id>"`` (``tests/`` on the path) so that worker
processes register them on import, as ``gym.make`` does. Its own checks: ``tests/test_fake_env.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from vicbench.episode_record import EpisodeRecord
from vicbench.errors import VicbenchError
from vicbench.optimize import EnergyTank, StiffnessQPParams, damping_from_stiffness

MODULE = __name__
NOMINAL_ID = "vicbench_test/FakeCleaning-v0"
DISTURBED_ID = "vicbench_test/FakeCleaningDisturbed-v0"
TICK = 1e-3
TABLE_Z = 0.40
K_ENV = 5000.0
X_TOP, X_BOTTOM, Y0, SHIFT = 0.80, 0.70, 0.10, 0.07
DEPTH, LIFT_CLEAR, F_D, MU = 0.02, 0.04, 10.0, 0.4


def fake_env_ids() -> dict[str, str]:
    """Condition -> importable fake env id (for ``SuiteConfig.env_ids``)."""
    return {"nominal": f"{MODULE}:{NOMINAL_ID}", "disturbed": f"{MODULE}:{DISTURBED_ID}"}


@dataclass(frozen=True)
class FakeParams:
    """What the real envs expose as ``env.unwrapped.params`` (the part the policies read)."""

    qp: StiffnessQPParams = field(default_factory=StiffnessQPParams)
    dt: float = TICK


class FakeCleaningEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """Two strokes and one return in ``max_episode_seconds``; Dict observation of the real contract."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - gymnasium convention

    def __init__(
        self,
        disturbed: bool = False,
        max_episode_seconds: float = 0.6,
        decision_every: int = 10,
        force_noise: float = 0.2,
        lift: float = 0.06,
    ) -> None:
        self.disturbed = bool(disturbed)
        self.duration = float(max_episode_seconds)
        self.decision_every = int(decision_every)
        self.force_noise = float(force_noise)
        self.lift = float(lift)
        self.params = FakeParams(dt=TICK * self.decision_every)
        self.control_dt = TICK * self.decision_every
        qp = self.params.qp
        self.action_space = spaces.Box(qp.k_min_array.copy(), qp.k_max_array.copy(), shape=(3,), dtype=np.float64)
        vec = spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64)
        one = spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float64)
        names3 = ("pos", "vel", "pos_error", "force_est", "ref_pos", "ref_vel", "ref_force", "ref_force_std")
        obs = {n: vec for n in names3}
        obs["stiffness_prev"] = vec
        obs.update(tank_energy=one, time=one, phase=one)
        self.observation_space = spaces.Dict(obs)
        self.n_ticks = round(self.duration / TICK)
        self.window = (0.1 * self.duration, 0.25 * self.duration)
        self._log: dict[str, list[Any]] = {}
        self._done = True

    # --- reference and plant -------------------------------------------------
    def _reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        third = self.duration / 3.0
        phase = min(2, int(t // third))
        s = (t - phase * third) / third
        if phase % 2 == 0:
            y = Y0 - SHIFT * (phase // 2)
            pos = np.array([X_TOP - (X_TOP - X_BOTTOM) * s, y, TABLE_Z - DEPTH])
            vel = np.array([-(X_TOP - X_BOTTOM) / third, 0.0, 0.0])
            force = np.array([0.0, 0.0, F_D])
        else:
            pos = np.array([X_BOTTOM + (X_TOP - X_BOTTOM) * s, Y0 - SHIFT * s, TABLE_Z + LIFT_CLEAR])
            vel = np.array([(X_TOP - X_BOTTOM) / third, -SHIFT / third, 0.0])
            force = np.zeros(3)
        return pos, vel, force, phase

    def _table_lift(self, t: float) -> float:
        t0, t1 = self.window
        if not self.disturbed or not t0 <= t < t1:
            return 0.0
        return self.lift * np.sin(np.pi * (t - t0) / (t1 - t0))

    def _obs(self) -> dict[str, np.ndarray]:
        ref_pos, ref_vel, ref_force, phase = self._reference(self._t)
        return {
            "pos": self._pos.copy(),
            "vel": self._vel.copy(),
            "pos_error": self._pos - ref_pos,
            "force_est": self._force_est.copy(),
            "ref_pos": ref_pos,
            "ref_vel": ref_vel,
            "ref_force": ref_force,
            "ref_force_std": np.full(3, 0.5),
            "stiffness_prev": self._k.copy(),
            "tank_energy": np.array([self._tank.energy]),
            "time": np.array([self._t]),
            "phase": np.array([float(phase)]),
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):  # type: ignore[override]
        super().reset(seed=seed)
        self._t = 0.0
        self._tick = 0
        ref_pos, ref_vel, _, _ = self._reference(0.0)
        self._pos, self._vel = ref_pos.copy(), ref_vel.copy()
        self._force_est = np.zeros(3)
        self._k = self.params.qp.k_min_array.copy()
        self._tank = EnergyTank(self.params.qp)
        self._log = {
            k: []
            for k in (
                "t",
                "pos",
                "vel",
                "ref_pos",
                "ref_vel",
                "ref_force",
                "force_true",
                "force_est",
                "stiffness",
                "tank_energy",
                "phase",
                "in_contact",
                "disturbance",
                "human_force",
                "table_lift",
                "torque_saturated",
            )
        }
        self._stop: tuple[bool, float, str] = (False, float("nan"), "")
        self._done = False
        return self._obs(), {"safety_stop": False, "stop_reason": "", "contact_force": np.zeros(3)}

    def step(self, action: np.ndarray):  # type: ignore[override]
        if self._done:
            raise VicbenchError("step() after the episode ended; call reset()")
        k = np.clip(np.asarray(action, dtype=np.float64), self.action_space.low, self.action_space.high)
        if k.shape != (3,) or not np.all(np.isfinite(k)):
            raise VicbenchError(f"action: expected 3 finite stiffness values, got {action!r}")
        d = damping_from_stiffness(self._k)
        force = np.zeros(3)
        for _ in range(self.decision_every):
            t = self._tick * TICK
            ref_pos, ref_vel, ref_force, phase = self._reference(t)
            lift = self._table_lift(t)
            table = TABLE_Z + lift
            pos = ref_pos.copy()
            force = np.zeros(3)
            in_contact = ref_pos[2] < table
            if in_contact:
                pos[2] = (k[2] * ref_pos[2] + K_ENV * table) / (k[2] + K_ENV)
                force[2] = K_ENV * (table - pos[2])
                saw = 2.0 * ((t * 25.0) % 1.0) - 1.0 if force[2] > 12.0 else 0.0
                force[0] = -MU * force[2] * np.sign(ref_vel[0]) * (1.0 + 0.4 * saw)
                pos[0] = ref_pos[0] + force[0] / k[0]
            force += self.np_random.normal(0.0, self.force_noise, 3)
            vel = (pos - self._pos) / TICK if self._tick else ref_vel.copy()
            e = pos - ref_pos
            self._tank.step(k, e, vel, d, TICK)
            self._pos, self._vel = pos, vel
            self._force_est = force + self.np_random.normal(0.0, self.force_noise, 3)
            t0, t1 = self.window
            active = self.disturbed and t0 <= t < t1
            for name, value in (
                ("t", t),
                ("pos", pos),
                ("vel", vel),
                ("ref_pos", ref_pos),
                ("ref_vel", ref_vel),
                ("ref_force", ref_force),
                ("force_true", force),
                ("force_est", self._force_est),
                ("stiffness", k.copy()),
                ("tank_energy", self._tank.energy),
                ("phase", phase),
                ("in_contact", bool(in_contact)),
                ("disturbance", 0 if active else -1),
                ("human_force", np.zeros(3)),
                ("table_lift", lift),
                ("torque_saturated", bool(force[2] > 50.0)),
            ):
                self._log[name].append(value)
            self._tick += 1
            self._t = self._tick * TICK
            fmax = self.params.qp.F_max_array
            if np.any(np.abs(force) > fmax):
                self._stop = (True, t, "force_limit")
                break
            if self._tick >= self.n_ticks:
                break
        self._k = k
        terminated = self._stop[0] or self._tick >= self.n_ticks
        self._done = terminated
        info = {"safety_stop": self._stop[0], "stop_reason": self._stop[2], "contact_force": force}
        return self._obs(), 0.0, terminated, False, info

    def episode_record(self) -> EpisodeRecord:
        """The record of the episode that just ended."""
        if not self._done or not self._log.get("t"):
            raise VicbenchError("episode_record(): the episode has not ended")
        kinds = {"phase": np.int64, "disturbance": np.int64, "in_contact": bool, "torque_saturated": bool}
        arrays = {k: np.asarray(v, dtype=kinds.get(k, np.float64)) for k, v in self._log.items()}
        strokes = tuple(((X_TOP, Y0 - SHIFT * i), (X_BOTTOM, Y0 - SHIFT * i)) for i in range(2))
        windows = ({"name": "table_lift", "t0": self.window[0], "t1": self.window[1]},) if self.disturbed else ()
        return EpisodeRecord(
            **arrays,
            safety_stop=self._stop[0],
            stop_time=self._stop[1],
            stop_reason=self._stop[2],
            duration=self.duration,
            strokes=strokes,
            tank_eps=self.params.qp.eps,
            disturbance_windows=windows,
            meta={"env": "fake"},
        )


def register_fake_envs() -> None:
    """Register both fake ids (idempotent)."""
    for env_id, disturbed in ((NOMINAL_ID, False), (DISTURBED_ID, True)):
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=f"{MODULE}:FakeCleaningEnv", kwargs={"disturbed": disturbed})


register_fake_envs()
