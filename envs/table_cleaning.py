"""The table-cleaning task as a Gymnasium environment (paper sec. IV; Fig. 5 nominal, Fig. 6 disturbed).

One env step is one 1 kHz control tick by default (``decision_every`` ticks
otherwise, the stiffness held between decisions). The action is the
translational stiffness k (N/m) of the whole-body impedance controller; the
learned reference (GMR of the demonstrations) gives x_d and F_d; the
rotational stiffness is constant. Every tick:

1. disturbances command the table lift and the human's grasp force;
2. the controller tracks x_d(t) with stiffness k, the plant steps once;
3. the momentum observer updates F_ext_hat, the energy tank (the paper's,
   corrected port) runs as an observer of the applied stiffness;
4. the safety monitor stops the robot if |F| exceeds F_max on any axis;
5. everything is recorded for the episode's :class:`EpisodeRecord`.

Physics readouts live in :class:`vicbench.robot.plant.MocaPlant`, the task's
reference and phases in :mod:`vicbench.envs.reference`, the disturbances in
:mod:`vicbench.envs.disturbances`; this module is the loop.
"""

from __future__ import annotations

import math
import warnings
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

import vicbench
from vicbench.closed_loop import ClosedLoop
from vicbench.control.momentum_observer import MomentumObserver
from vicbench.envs.display import display_problem, human_render_available
from vicbench.envs.disturbances import DisturbanceSchedule, DisturbanceSpec, TableShake, disturbance_program
from vicbench.envs.interface import CONDITIONS as CONDITION_SPECS
from vicbench.envs.interface import SafetySignal, observation_space
from vicbench.envs.params import TableCleaningParams, resolve_params
from vicbench.envs.random_program import RANDOM, draw_program
from vicbench.envs.reference import Reference, load_reference
from vicbench.envs.rendering import make_renderer, render_fps
from vicbench.envs.reward import DecisionTerms, decision_terms, weighted_reward
from vicbench.episode_record import RECORD_FIELDS, EpisodeRecord
from vicbench.errors import ConfigError
from vicbench.kernels import mujoco_api, packed, tiers
from vicbench.kernels.tiers import ENV_KERNELS, kernels
from vicbench.optimize import DampingModel
from vicbench.robot.ik import TOOL_DOWN, solve_arm_ik

tick = kernels("env_tick")
imp = kernels("impedance")

CONDITIONS = tuple(c.name for c in CONDITION_SPECS)
_NOISE_CHUNK = 1024


_START_CONFIGURATIONS: dict[tuple[Any, ...], np.ndarray] = {}
"""Start configuration per (robot, start position, seed posture): the IK runs once per process."""


def disturbance_streams(rng: np.random.Generator, specs: Sequence[DisturbanceSpec]) -> list[np.random.Generator]:
    """One random stream per disturbance, keyed by its name (and its repeat count): a disturbance draws the
    same values for a seed whatever else the program holds (the ``per-disturbance`` suite draws each of the
    paper's six exactly as the ``disturbed`` program does)."""
    root = rng.bit_generator.seed_seq
    seen: dict[str, int] = {}
    out = []
    for i, spec in enumerate(specs):
        name = spec.name or f"#{i}"
        n = seen.get(name, 0)
        seen[name] = n + 1
        key = zlib.crc32(f"{name}/{n}".encode())
        seq = np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, key))
        out.append(np.random.Generator(np.random.PCG64(seq)))
    return out


_F64 = np.dtype(np.float64)
_NO_DECISION = (0.0, 0.0, 0.0, False)
_DECISION_INFO = ("reward_force", "reward_position", "reward_stiffness", "action_clipped", "clipped_actions")
"""The info keys of a step that reset's info has not (one dict literal builds both)."""
_NONE = np.empty(0)  # run_ticks without an action / an observation to write (the same array type: one compile)


class Decision(NamedTuple):
    """One action held over the ticks of a decision: the applied stiffness and whether it was clipped.

    What else the decision's ticks hold constant (the tank's damping) and accumulate (the reward sums)
    lives in the environment's running state (``kernels.env_tick.E_*``), set by ``begin_decision``.
    """

    k: np.ndarray
    clipped: bool


def _stiffness_action(action: Any) -> np.ndarray:
    """The action as a float64 (3,) of finite numbers, or a ConfigError naming what is wrong."""
    what = "action: expected 3 finite real numbers (k_x, k_y, k_z in N/m)"
    if isinstance(action, (str, bytes, Mapping)):
        raise ConfigError(f"{what}, got {type(action).__name__} {action!r:.80}")
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ConfigError(f"{what}, got {type(action).__name__} ({exc})") from None
    if raw.dtype.kind not in "iuf":
        raise ConfigError(f"{what}, got an array of dtype {raw.dtype} ({type(action).__name__} {action!r:.80})")
    a = raw.astype(np.float64).reshape(-1)
    if a.shape != (3,):
        raise ConfigError(f"action: expected shape (3,) (k_x, k_y, k_z in N/m), got {np.shape(action)}")
    if not np.isfinite(a).all():
        raise ConfigError(f"action: stiffness must be finite, got {a.tolist()}")
    return a


class TableCleaningEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """MOCA cleans a table following a learned reference; the policy chooses the stiffness."""

    RENDER_MODES: ClassVar[tuple[str, ...]] = ("rgb_array", "human")

    @property  # type: ignore[override]
    def metadata(self) -> dict[str, Any]:  # type: ignore[override]
        """Render modes of this machine: "human" only where a window can open.

        So gymnasium's ``check_env`` (which renders every declared mode) passes on a headless
        machine. A property, not a class dict: ``gym.make(render_mode="human")`` then reaches
        ``__init__``, which raises a clear ``ConfigError`` there (instead of gymnasium silently
        wrapping the env in its pygame ``HumanRendering``).
        """
        modes = list(self.RENDER_MODES) if human_render_available() else ["rgb_array"]
        return {"render_modes": modes, "render_fps": render_fps(getattr(self, "control_dt", None))}

    def __init__(
        self,
        condition: str = "nominal",
        reference: str | Path | None = None,
        disturbances: Sequence[DisturbanceSpec | dict[str, Any]] | str | Path | None = None,
        params: TableCleaningParams | str | Path | dict[str, Any] | None = None,
        decision_every: int | None = None,
        max_episode_seconds: float | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 640),
    ) -> None:
        if not isinstance(condition, str) or condition not in CONDITIONS:
            raise ConfigError(f"condition: expected one of {CONDITIONS}, got {condition!r}")
        if render_mode == "human":
            problem = display_problem()
            if problem:
                raise ConfigError(
                    f"render_mode='human' needs a display ({problem}); use render_mode='rgb_array' "
                    "(headless with MUJOCO_GL=egl or osmesa)"
                )
        elif render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode: expected one of {['rgb_array', 'human']} or None, got {render_mode!r}")
        if (
            not isinstance(render_size, (tuple, list))
            or len(render_size) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 8192 for v in render_size)
        ):
            raise ConfigError(f"render_size: expected (height, width), integers in [1, 8192], got {render_size!r}")
        if reference is not None and not isinstance(reference, (str, Path)):
            raise ConfigError(
                f"reference: expected a model file path (str or Path) or None, got {type(reference).__name__} "
                f"{reference!r}"
            )
        p = resolve_params(params)
        changes: dict[str, Any] = {}
        if decision_every is not None:
            changes["decision_every"] = decision_every
        if max_episode_seconds is not None:
            changes["max_episode_seconds"] = max_episode_seconds
        if changes:
            import dataclasses

            p = dataclasses.replace(p, **changes)
        self.params = p
        self.condition = condition
        self.render_mode = render_mode
        self._render_size = render_size
        self.reference: Reference = load_reference(reference, p.contact_threshold)
        # disturbances="random": a new program per reset (vicbench.envs.random_program)
        self._random_program = (isinstance(disturbances, str) and disturbances == RANDOM) or (
            condition == RANDOM and disturbances is None
        )
        self.disturbance_specs = (
            () if self._random_program else disturbance_program(condition, disturbances, p.task.n_strokes)
        )
        self.control_dt = p.dt * p.decision_every

        qp = p.qp
        self._k_min = np.array(qp.k_min, dtype=np.float64)
        self._k_max = np.array(qp.k_max, dtype=np.float64)
        self._f_max = np.array(qp.F_max, dtype=np.float64)
        self._inv_k_range = 1.0 / np.maximum(self._k_max - self._k_min, 1e-9)
        self._k_min_list = self._k_min.tolist()  # the reward's stiffness term, in Python floats
        self._inv_k_range_list = self._inv_k_range.tolist()
        self.action_space = spaces.Box(self._k_min.copy(), self._k_max.copy(), shape=(3,), dtype=np.float64)

        self.loop = ClosedLoop(p.scene, p.controller)
        self._data = self.loop.plant.data  # the plant's MjData, one for its lifetime
        self._controller = self.loop.controller
        self._views = self._controller.views
        terms = self.loop.controller.terms
        self.observer = MomentumObserver(terms.model, p.observer_gain, views=self.loop.controller.views)
        traj = self.reference.trajectory
        self._ref_mean = traj.mean
        self._ref_std = self.reference.force_std
        self._phase_of_tick = self.reference.phase_of_tick
        self._phase_float = self._phase_of_tick.astype(np.float64)  # the observation's phase entry
        self._n_ref = traj.n_samples
        duration = traj.t_end + p.end_hold
        if p.max_episode_seconds is not None:
            duration = min(duration, p.max_episode_seconds)
        self._max_ticks = max(1, math.ceil(duration / p.dt - 1e-9))
        self._truncating = p.max_episode_seconds is not None and p.max_episode_seconds < traj.t_end + p.end_hold
        self.observation_space = observation_space(
            p,
            len(self.reference.windows),
            reference_mean=self._ref_mean,
            reference_force_std=self._ref_std,
            episode_ticks=self._max_ticks,
        )
        self.start_configuration = self._start_configuration()
        """The arm's joint angles (7,) at every reset: the TCP at the reference's first position, tool down
        (read-only; :func:`vicbench.policies.env_access.start_configuration` gives a copy)."""
        end = traj.t_end + p.end_hold  # the whole task (a max_episode_seconds cut is the user's choice)
        for spec in self.disturbance_specs:  # fail now, not at reset, if a spec names a missing phase
            planned = spec.schedule(list(self.reference.windows), None)
            if planned.t0 >= end:
                warnings.warn(
                    f"disturbance {spec.name!r} starts at t = {planned.t0:g} s, after the task ends "
                    f"(t = {end:g} s): it never fires",
                    UserWarning,
                    stacklevel=2,
                )
            if isinstance(spec, TableShake) and round(spec.duration * spec.frequency) < 1:
                warnings.warn(
                    f"TableShake.duration: {spec.duration:g} s is shorter than half a cycle at "
                    f"{spec.frequency:g} Hz; the shake runs one whole cycle, {planned.t1 - planned.t0:g} s",
                    UserWarning,
                    stacklevel=2,
                )
        self._renderer = None
        self._viewer = None
        self._alloc_record()
        self.schedule = DisturbanceSchedule((), p.dt, self._max_ticks)
        """This episode's disturbances on the tick grid (set at each reset)."""
        self.last_decision: DecisionTerms | None = None
        """The unweighted reward sums of the last decision (:mod:`vicbench.envs.reward`); None before one."""
        self._needs_reset = True
        tiers.prepare(ENV_KERNELS)  # a cold cache: compiled in the background, interpreted until then

    # -- setup -------------------------------------------------------------
    def _start_configuration(self) -> np.ndarray:
        x0 = self._ref_mean[0, 0:3]
        seed = np.concatenate([np.zeros(3), self.loop.plant.params.arm_init])
        scene = self.params.scene
        key = (repr(scene.base), repr(scene.tool), x0.tobytes(), seed.tobytes())
        q = _START_CONFIGURATIONS.get(key)
        if q is None:
            q = solve_arm_ik(self.loop.controller.terms.model, x0, TOOL_DOWN, seed)
            q.flags.writeable = False
            _START_CONFIGURATIONS[key] = q
        return q

    def _alloc_record(self) -> None:
        """Preallocate the episode record (float and integer matrices, ``kernels.env_tick.R_*``/``RI_*`` columns)
        and the running state the per-tick kernels update in place."""
        n = self._max_ticks
        self._rec = np.zeros((n, tick.R_SIZE))
        self._rec_i = np.zeros((n, tick.RI_SIZE), dtype=np.int64)
        self._st = np.zeros(tick.E_SIZE)
        p = self.params
        ep = np.zeros(tick.EP_SIZE)
        ep[tick.EP_DT] = p.dt
        ep[tick.EP_FORCE_SCALE] = p.reward.force_scale
        ep[tick.EP_POSITION_SCALE] = p.reward.position_scale
        ep[tick.EP_F_MAX : tick.EP_F_MAX + 3] = self._f_max
        ep[tick.EP_SAFETY_TRUE] = 1.0 if p.safety_signal is SafetySignal.TRUE else 0.0
        ep[tick.EP_K_MIN : tick.EP_K_MIN + 3] = p.qp.tank.k_min
        ep[tick.EP_EPS] = p.qp.tank.eps
        ep[tick.EP_T_MAX] = math.inf if p.qp.tank.T_max is None else p.qp.tank.T_max
        ep[tick.EP_GAIN] = self.observer.gain
        self._ep = ep
        self._rot_d = np.ascontiguousarray(TOOL_DOWN, dtype=np.float64)
        self._k_buf = np.zeros(3)
        self._no_noise = np.zeros(7)
        self._noise = np.zeros((1, 7))  # replaced by the first chunk of a noisy episode
        self._run_result = np.zeros(tick.RT_SIZE, dtype=np.int64)
        assert (tick.RT_TICKS, tick.RT_SATURATED, tick.RT_STATUS, tick.RT_AXIS, tick.RT_CLIP) == (0, 1, 2, 3, 4)
        assert (tick.E_HUMAN, tick.E_TICKS, tick.E_FORCE_SQ, tick.E_POS_SQ, tick.E_SATURATED) == tuple(
            tick.E_TANK + c for c in (1, 4, 5, 6, 7)
        )  # end_decision reads them as one slice
        self._noisy = p.torque_noise > 0.0

        self._dt = p.dt
        self._reward_weights = p.reward
        self._decision_every = p.decision_every
        self._obs_slices = tuple((key, slice(a, a + n)) for key, a, n in tick.OBS_LAYOUT)
        self._human_zero = np.zeros(3)
        self._f_true = np.zeros(3)
        self._applied_damping = p.tank_damping is DampingModel.APPLIED
        self._two_zeta = 2.0 * p.qp.damping_ratio
        # run_ticks's arguments after the action: what start_decision and the observation read
        self._decision_args = (
            self._k_min, self._k_max, self._applied_damping, self._two_zeta, self._ref_std, self._phase_float, p.dt
        )  # fmt: skip

    # -- gymnasium API ---------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        p = self.params
        # Independent streams, so the nominal variation of a seed is the same in every condition.
        jitter_rng, self._noise_rng, disturbance_rng = self.np_random.spawn(3)
        windows = list(self.reference.windows)
        if self._random_program:
            self.disturbance_specs = draw_program(disturbance_rng, windows)
        streams = (
            disturbance_streams(disturbance_rng, self.disturbance_specs)
            if p.randomize_disturbances
            else [None] * len(self.disturbance_specs)
        )
        scheduled = [spec.schedule(windows, rng) for spec, rng in zip(self.disturbance_specs, streams, strict=True)]
        # Episode-to-episode variation of the nominal conditions (seeded).
        self._table_offset = float(jitter_rng.uniform(-1.0, 1.0)) * p.table_height_jitter
        friction_scale = 1.0 + float(jitter_rng.uniform(-1.0, 1.0)) * p.friction_jitter
        self.loop.reset(arm_q=self.start_configuration, friction_scale=friction_scale, table_offset=self._table_offset)
        plant = self.loop.plant
        self.observer.reset(plant.q, plant.qd)  # evaluates the model views at the start state
        self._evaluated_at = plant.data.time  # simulated time of the state the model views hold
        self._tick = 0
        st = self._st
        st[:] = 0.0
        st[tick.E_K : tick.E_K + 3] = self._k_min
        st[tick.E_POS : tick.E_POS + 3] = self.loop.tcp_pose()[0]
        damping = self.loop.controller.damping_matrix(plant.q, plant.qd, self._k_min)
        st[tick.E_DAMPING : tick.E_DAMPING + 9] = damping[:3, :3].reshape(-1)
        st[tick.E_TANK] = p.qp.tank.T0
        self._rec_i[:, tick.RI_DISTURBANCE] = -1
        self.schedule = DisturbanceSchedule(scheduled, p.dt, self._max_ticks)
        self._undisturbed()
        ctrl = self.loop.controller
        v = ctrl.views
        q, qd, mj_ctrl, act = self.loop.kernel_args()
        par, gains, base_velocity, out = ctrl.kernel_args()
        self._out = out
        model_args = (v.mass_matrix, v.bias, v.gravity, v.joint_jacobians, v.joint_rotation, v.joint_translation)
        # The kernels' arguments that stay the same objects for the episode (views and state arrays).
        self._control_args = (
            *model_args, q, qd, self._ref_mean, self._rot_d, par, gains, base_velocity, out, mj_ctrl, act, st,
            self._ep,
        )  # fmt: skip
        step_args = self.loop.plant.kernel_step_args()
        # One compiled call runs the tick's control and physics (when compiled code can call MuJoCo).
        self._control_step_args = None if step_args is None else (*self._control_args, *step_args)
        self._observe_args = (
            v.mass_matrix, v.gravity, v.coriolis_t_qd, v.joint_jacobians, v.joint_rotation, v.joint_translation,
            v.frame_placement, qd, out, self.observer.state, self.observer.tcp, st, self._ep,
            self._ref_mean, self._rec, self._rec_i, self._phase_of_tick,
        )  # fmt: skip
        self._q, self._qd = q, qd
        self._foam_state = plant.foam.state
        layout = mujoco_api.DATA_LAYOUT
        # Undisturbed ticks run in one compiled call (run_ticks) when compiled code can read MuJoCo's data.
        self._run_pack = None  # None: every tick through the per-tick path
        if step_args is not None and layout is not None:
            run_args = (
                *self._control_step_args, *v.model_args(), v.joint_rotations, v.joint_translations,
                v.coriolis_t_qd, v.frame_placement, self.observer.state, self.observer.tcp, self._rec, self._rec_i,
                self._phase_of_tick, layout, plant.pad_limit_joints(), int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT),
                plant.table_surface_site(), p.scene.table_height, self._table_offset, self._f_true, p.safety_stop,
            )  # fmt: skip
            # run_ticks's episode-constant arguments as one pack (a 12-argument call; the pack holds them alive)
            self._packed = packed.pack(
                tick.RUN_TICKS_PACK, (*run_args, self._n_ref, self._max_ticks, *self._decision_args)
            )
            self._run_pack = self._packed.args()  # only now: a pack that failed leaves the compiled loop off
        self._noise_left = 0
        self._stopped = False
        self._stop_time = math.nan
        self._stop_reason = ""
        self._clipped_actions = 0
        self._needs_reset = False
        return self._observation(), self._info(False, self._st.item(tick.E_TANK))

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        n = self._decision_every
        if type(action) is np.ndarray and action.dtype == _F64 and action.shape == (3,) and self._undisturbed_for(n):
            # The whole decision in one compiled call: clip and start, its ticks, the observation after them.
            # The action is copied into k (clipped there in place): always the array type compiled for, whatever
            # the caller's array (read-only, strided).
            k = action.copy()
            obs = np.empty(tick.OBS_SIZE)
            self._run_compiled(k, n, k, obs)  # counts a clipped action before anything can raise
            code = self._clip_code
            if code < 0:
                raise ConfigError(f"action: stiffness must be finite, got {action.tolist()}")
            return self.end_decision(Decision(k, code == 1), obs)
        decision = self.begin_decision(action)
        self.run_ticks(decision, n)
        return self.end_decision(decision)

    def _compiled_ticks(self) -> int:
        """How many ticks from now the compiled loop may run (0: none): up to the next change of the
        disturbance schedule, while none acts, no mode blend runs and the model views hold the current state."""
        schedule = self.schedule
        if (
            self._run_pack is None
            or schedule.active
            or self._controller.blending
            or self._data.time != self._evaluated_at
        ):
            return 0
        return max(0, schedule.next_change - self._tick)

    def _undisturbed_for(self, n: int) -> bool:
        """Whether the next ``n`` ticks can all run in one compiled call (:meth:`_compiled_ticks`, and the sensor
        noise chunk covers them)."""
        if self._needs_reset or self._compiled_ticks() < n:
            return False
        if self._noisy:
            if self._noise_left == 0:
                self._refill_noise()
            return self._noise_left >= n
        return True

    # -- one decision: begin, ticks, end (the Gymnasium step and the dm_control Task both run these) ----------
    def begin_decision(self, action: np.ndarray) -> Decision:
        """Validate and clip ``action`` and fix what the decision's ticks hold constant."""
        if self._needs_reset:
            raise ConfigError("step: call reset() before step() (and after an episode ends)")
        if type(action) is np.ndarray and action.dtype == _F64 and action.shape == (3,):
            # already a float64 (3,): finiteness is checked while clipping; a read-only or strided array is
            # copied, so the kernel always sees the one array type it is compiled for
            a = action if action.flags.writeable and action.flags.c_contiguous else action.copy()
        else:
            a = _stiffness_action(action)
        k = np.empty(3)
        # Clip; then this decision's reward sums start at 0 and the tank's damping comes from the previous
        # decision: the controller's applied damping, or eq. (16) from the previous stiffness, as the QP assumed.
        code = tick.start_decision(a, self._k_min, self._k_max, k, self._st, self._applied_damping, self._two_zeta)
        if code < 0:
            raise ConfigError(f"action: stiffness must be finite, got {a.tolist()}")
        self._clipped_actions += code
        return Decision(k, code == 1)

    def run_ticks(self, decision: Decision, n: int) -> None:
        """Up to ``n`` 1 kHz ticks of ``decision``; stops early at a safety stop or the episode's end.

        Each tick: disturbances (only where the schedule changes or one acts), the tank and the controller,
        the physics step, the model terms at the state reached (for the observer and the next tick), the
        contact force, the observer, the record row, the reward sums and the safety check. The ticks up to the
        next change of the disturbance schedule, while none acts and no mode blend runs, go through one
        compiled call (:meth:`_run_compiled`); the others one by one (:meth:`_tick_python`), the same bits.
        """
        left = n
        while left > 0 and not self._stopped and self._tick < self._max_ticks:
            compiled = self._compiled_ticks()
            if compiled > 0:
                left -= self._run_compiled(decision.k, min(left, compiled))
            else:
                self._tick_python(decision.k)
                left -= 1

    def _run_compiled(self, k: np.ndarray, batch: int, action: np.ndarray = _NONE, obs: np.ndarray = _NONE) -> int:
        """Up to ``batch`` undisturbed ticks in one call of :func:`~vicbench.kernels.env_tick.run_ticks`; the
        ticks run. With ``action`` the call starts the decision (clipped into ``k``; ``RT_CLIP`` says how), with
        ``obs`` it writes the observation after the ticks."""
        ctrl, result, i = self._controller, self._run_result, self._tick
        row = -1
        if self._noisy:
            if self._noise_left == 0:
                self._refill_noise()
            batch = min(batch, self._noise_left)
            row = _NOISE_CHUNK - self._noise_left
        tick.run_packed(*self._run_pack, self._noise, row, k, i, batch, result, action, obs)
        ran, saturated, status, axis, clip = result.tolist()  # RT_TICKS, RT_SATURATED, RT_STATUS, RT_AXIS, RT_CLIP
        self._clip_code = clip
        if clip > 0:  # the call started the decision with a clipped action (counted before a failure raises)
            self._clipped_actions += clip
        self._tick = i + ran
        if row >= 0:
            self._noise_left -= ran
        if saturated:
            ctrl.saturation_count += saturated
        self._views.invalidate()  # the loop rewrote the views in place: their cache key is stale
        self._evaluated_at = self._data.time
        if status:
            ctrl.raise_failure(status)
        if axis == -2:
            raise np.linalg.LinAlgError("momentum observer: arm Jacobian is singular")
        if axis >= 0:  # a safety stop (run_ticks stops there only when the monitor is on)
            self._safety_stop(self._tick - 1, axis)
        return ran

    def _tick_python(self, k: np.ndarray) -> None:
        """One tick from Python: the disturbances' commands, then the compiled pieces of the tick."""
        p = self.params
        plant = self.loop.plant
        ctrl = self.loop.controller
        views = ctrl.views
        d = plant.data
        schedule = self.schedule
        i = self._tick
        j = i if i < self._n_ref else self._n_ref - 1
        if i >= schedule.next_change and not schedule.update(i):
            self._undisturbed()  # back to the undisturbed commands
        active = self._disturb(i * p.dt) if schedule.active else -1
        ctrl.advance_blend()
        q, qd = self._q, self._qd
        if d.time != self._evaluated_at:  # the state moved since the last evaluation (e.g. a user's own tick)
            views.evaluate(q, qd)
        if self._control_step_args is not None:
            status = tick.control_step(*self._control_step_args, k, j)  # the tank, the controller, the physics
            if status:
                ctrl.raise_failure(status)
        else:  # pragma: no cover - compiled code cannot call this MuJoCo build or read its data
            status = tick.control(*self._control_args, k, j)
            if status:
                ctrl.raise_failure(status)
            plant.step()
        if self._out[imp.O_ANY_SATURATED] != 0.0:
            ctrl.saturation_count += 1
        views.evaluate_new_state(q, qd)  # the model terms at the state reached, for observer and next tick
        self._evaluated_at = d.time
        noise = self._next_noise() if p.torque_noise > 0.0 else self._no_noise  # joint torque sensors
        contacts = d.contact  # the contact force that acted during this step (oracle: plant.contact_force())
        table_lift = plant.table_surface_position()[2] - p.scene.table_height - self._table_offset
        axis = tick.observe(
            *self._observe_args, noise, j, i, d.efc_force, contacts.efc_address, contacts.frame, d.ncon,
            self._f_true, self._foam_state, plant.pad_limit(), active, table_lift,
        )  # fmt: skip
        self._tick = i + 1
        if axis >= 0 and p.safety_stop:
            self._safety_stop(i, axis)
        elif axis == -2:
            raise np.linalg.LinAlgError("momentum observer: arm Jacobian is singular")

    def _safety_stop(self, i: int, axis: int) -> None:
        """The safety monitor stopped the episode at tick ``i`` (the signal above F_max along ``axis``)."""
        dt = self.params.dt
        self._stopped = True
        self._stop_time = i * dt + dt
        self._stop_reason = f"force_limit_{'xyz'[axis]}"

    def _refill_noise(self) -> None:
        self._noise = self._noise_rng.normal(0.0, self.params.torque_noise, (_NOISE_CHUNK, 7))
        self._noise_left = _NOISE_CHUNK

    def _next_noise(self) -> np.ndarray:
        """The torque sensors' error of this tick: the same stream as one draw of 7 per tick, drawn 1024 ticks
        at a time."""
        if self._noise_left == 0:
            self._refill_noise()
        noise = self._noise[_NOISE_CHUNK - self._noise_left]
        self._noise_left -= 1
        return noise

    def end_decision(
        self, decision: Decision, obs: np.ndarray | None = None
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Reward, termination and info of a decision whose ticks have run (the Gymnasium step's return);
        ``obs``: the observation buffer already written after them (else it is computed here)."""
        # E_TANK, E_HUMAN (3), E_TICKS, E_FORCE_SQ, E_POS_SQ, E_SATURATED
        tank, _, _, _, ticks, force_sq, pos_sq, saturated = self._st[tick.E_TANK : tick.E_SATURATED + 1].tolist()
        terms = decision_terms(ticks, force_sq, pos_sq, decision.k.tolist(), self._k_min_list, self._inv_k_range_list)
        self.last_decision = terms
        stopped = self._stopped
        reward, force_term, pos_term, k_term = weighted_reward(terms, self._reward_weights, stopped)
        ended = self._tick >= self._max_ticks
        terminated = stopped or (ended and not self._truncating)
        truncated = ended and not terminated
        if terminated or truncated:
            self._needs_reset = True
        info = self._info(saturated != 0.0, tank, (-force_term, -pos_term, -k_term, decision.clipped))
        return self._observation(obs), reward, terminated, truncated, info

    # -- disturbances ------------------------------------------------------------
    def _undisturbed(self) -> None:
        """The table at its episode height, no human force."""
        plant = self.loop.plant
        plant.set_table_lift(self._table_offset)
        plant.set_tcp_external_force(self._human_zero)
        self._st[tick.E_HUMAN : tick.E_HUMAN + 3] = 0.0

    def _disturb(self, t: float) -> int:
        """Apply the active disturbances at time t; return the index of the first active one (-1 if none)."""
        st = self._st
        pos, vel = st[tick.E_POS : tick.E_POS + 3], st[tick.E_VEL : tick.E_VEL + 3]
        lift, human, active = self.schedule.commands(t, pos, vel)
        plant = self.loop.plant
        plant.set_table_lift(self._table_offset + lift)
        plant.set_tcp_external_force(human)
        st[tick.E_HUMAN : tick.E_HUMAN + 3] = human
        return active

    # -- observation / info ------------------------------------------------------
    def _observation(self, buf: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """A fresh observation: one new buffer per call (``buf`` if it is already written), each value a view
        of it (never changed afterwards)."""
        if buf is None:
            i = self._tick
            j = i if i < self._n_ref else self._n_ref - 1  # the reference of the tick the next action will drive
            buf = tick.observation(self._st, self._ref_mean, self._ref_std, j, i * self._dt, self._phase_float.item(j))
        return {key: buf[s] for key, s in self._obs_slices}

    def _info(
        self, saturated: bool, tank: float, decision: tuple[float, float, float, bool] | None = None
    ) -> dict[str, Any]:
        """The info of reset (``decision`` None) or of a step: then ``decision`` = the weighted reward terms
        (force, position, stiffness) and whether the action was clipped (one dict, built in one go)."""
        i = self._tick - 1
        if i < 0:
            contact_force, in_contact, active, table_lift = np.zeros(3), False, -1, 0.0
        else:
            contact_force = self._f_true.copy()  # the last tick's, as its record row (R_FORCE_TRUE) holds it
            irow = self._rec_i[i].tolist()
            in_contact = irow[tick.RI_IN_CONTACT] != 0
            active = irow[tick.RI_DISTURBANCE]
            table_lift = self._rec.item(i, tick.R_TABLE_LIFT)
        disturbance = self.schedule.name(active) if active >= 0 else ""
        reward_force, reward_position, reward_stiffness, clipped = _NO_DECISION if decision is None else decision
        info = {
            "contact_force": contact_force,
            "in_contact": in_contact,
            "safety_stop": self._stopped,
            "stop_reason": self._stop_reason,
            "torque_saturated": saturated,
            "disturbance_active": active >= 0,
            "disturbance": disturbance,
            "table_lift": table_lift,
            "tank_energy": tank,
            "ticks": self._tick,
            "reward_force": reward_force,
            "reward_position": reward_position,
            "reward_stiffness": reward_stiffness,
            "action_clipped": clipped,
            "clipped_actions": self._clipped_actions,
        }
        if decision is None:  # reset: no decision yet, so no reward terms
            for key in _DECISION_INFO:
                del info[key]
        return info

    # -- episode record ----------------------------------------------------------
    def episode_record(self) -> EpisodeRecord:
        """Everything recorded since the last reset (arrays are copies)."""
        n = self._tick
        arrays = self._record_arrays(n)
        p = self.params
        return EpisodeRecord(
            **arrays,
            safety_stop=self._stopped,
            stop_time=self._stop_time,
            stop_reason=self._stop_reason,
            duration=self._max_ticks * p.dt,
            strokes=p.task.strokes(),
            pad_size=(p.scene.tool.pad_size[0], p.scene.tool.pad_size[1]),
            wipe_force=p.wipe_force,
            tank_eps=p.qp.eps,
            force_max=tuple(float(f) for f in p.qp.F_max),
            disturbance_windows=tuple(d.describe() for d in self.schedule.scheduled),
            meta={
                "condition": self.condition,
                "reference": self.reference.path,
                "vicbench": vicbench.__version__,
                "decision_every": p.decision_every,
                "clipped_actions": self._clipped_actions,
                "table_offset": getattr(self, "_table_offset", 0.0),
                "friction_scale": self.loop.plant.friction_scale,
                "phase_windows": [list(w) for w in self.reference.windows],
            },
        )

    def _record_arrays(self, n: int) -> dict[str, np.ndarray]:
        """The first ``n`` rows of the record matrices as the declared per-tick arrays (copies)."""
        matrices = {"f": self._rec[:n], "i": self._rec_i[:n]}
        arrays = {}
        for f in RECORD_FIELDS:
            matrix, col, width = tick.RECORD_COLUMNS[f.name]
            block = matrices[matrix][:, col] if width == 0 else matrices[matrix][:, col : col + width]
            arrays[f.name] = block != 0 if f.kind == "b" else block.copy()
        return arrays

    # -- rendering ----------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        import mujoco

        plant = self.loop.plant
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                h, w = self._render_size
                self._renderer = make_renderer(plant.model, h, w)
            self._renderer.update_scene(plant.data, camera="overview")
            return self._renderer.render()
        if self._viewer is None:
            try:
                import mujoco.viewer

                self._viewer = mujoco.viewer.launch_passive(plant.model, plant.data)
            except Exception as exc:  # no display
                raise ConfigError(f"render_mode='human' needs a display ({exc}); use render_mode='rgb_array'") from exc
        self._viewer.sync()
        return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
