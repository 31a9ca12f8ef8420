"""Kinesthetic teaching sessions: the simulated teacher demonstrates, the robot records.

:func:`record_demonstration` runs one demonstration at 1 kHz: the teacher's
hand wrench is applied to the tool in MuJoCo and measured (with sensor noise)
by the interface's F/T sensor; the admittance (eq. 6) turns the measurement
into x_d; the whole-body impedance controller (demo impedance
diag(500, 500, 500, 50, 50, 50)) follows it; the momentum observer estimates
the interaction force from joint torques, and the measured human wrench is
subtracted from it. What is recorded is what the real robot logs.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import vicbench
from vicbench.cleaning_task import CleaningTask
from vicbench.closed_loop import ClosedLoop
from vicbench.control.modes import MotionMode
from vicbench.control.momentum_observer import MomentumObserver
from vicbench.control.params import ControllerParams
from vicbench.errors import ConfigError, VicbenchError
from vicbench.io_atomic import to_jsonable
from vicbench.learning import Demonstration, save_demo_set
from vicbench.robot.ik import TOOL_DOWN, solve_arm_ik
from vicbench.robot.scene_params import SceneParams
from vicbench.teaching.admittance import AdmittanceInterface
from vicbench.teaching.teacher import SimulatedTeacher, TeacherParams
from vicbench.validation import check_range

ProgressFn = Callable[[int, int], None]


@dataclass(frozen=True)
class TeachingConfig:
    """Everything a teaching session depends on (the seed aside)."""

    task: CleaningTask = field(default_factory=CleaningTask)
    teacher: TeacherParams = field(default_factory=TeacherParams)
    scene: SceneParams = field(default_factory=SceneParams)
    demo_stiffness: float = 500.0
    demo_rot_stiffness: float = 50.0
    observer_gain: float = 100.0
    ft_noise: float = 0.05
    start_hover: float = 0.012
    end_hold: float = 1.0

    def __post_init__(self) -> None:
        check_range("TeachingConfig.demo_stiffness", self.demo_stiffness, 1.0, 5000.0)
        check_range("TeachingConfig.demo_rot_stiffness", self.demo_rot_stiffness, 0.1, 500.0)
        check_range("TeachingConfig.observer_gain", self.observer_gain, 1.0, 1e4)
        check_range("TeachingConfig.ft_noise", self.ft_noise, 0.0, 10.0)
        check_range("TeachingConfig.end_hold", self.end_hold, 0.0, 10.0)


def start_configuration(loop: ClosedLoop, task: CleaningTask, hover: float) -> np.ndarray:
    """Arm joint angles with the sponge ``hover`` m above the first stroke's top, tool down."""
    target = np.array([task.x_top, task.stroke_y(0), loop.plant.table_height + hover])
    seed = np.concatenate([np.zeros(3), loop.plant.params.arm_init])
    return solve_arm_ik(loop.controller.terms.model, target, TOOL_DOWN, seed)


def record_demonstration(
    seed: int, config: TeachingConfig | None = None, progress: ProgressFn | None = None
) -> Demonstration:
    """Run one seeded demonstration of the cleaning task and return its 1 kHz log."""
    if not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed: expected a non-negative integer, got {seed!r}")
    config = config or TeachingConfig()
    rng = np.random.default_rng(seed)
    dt = config.scene.timestep
    loop = ClosedLoop(config.scene, ControllerParams(dt=dt, rot_stiffness=config.demo_rot_stiffness))
    plant = loop.plant
    loop.reset(arm_q=start_configuration(loop, config.task, config.start_hover))
    x0, rot0 = loop.tcp_pose()
    interface = AdmittanceInterface(dt)
    interface.reset(x0, rot0)
    teacher = SimulatedTeacher(config.task, plant.table_height, config.teacher, rng, dt)
    observer = MomentumObserver(loop.controller.terms.model, config.observer_gain, views=loop.controller.views)
    observer.reset(plant.q, plant.qd)
    stiffness = np.full(3, config.demo_stiffness)

    n = math.ceil((teacher.duration + config.end_hold) / dt)
    log = {
        "t": np.empty(n),
        "x_d": np.empty((n, 3)),
        "xd_d": np.empty((n, 3)),
        "f_ext_hat": np.empty((n, 3)),
        "f_contact": np.empty((n, 3)),
        "mode": np.empty(n, dtype=np.int8),
        "admittance_level": np.empty(n, dtype=np.int8),
    }
    ee_pos, ee_vel = x0.copy(), np.zeros(3)
    contact_z = 0.0
    mode = MotionMode.MANIPULATION
    for i in range(n):
        t = i * dt
        buttons = teacher.buttons_at(t)
        if buttons.mode != mode:
            mode = buttons.mode
            loop.set_mode(mode)
        interface.buttons = buttons
        wrench = teacher.hand_wrench(t, ee_pos, ee_vel, contact_z)
        plant.set_tcp_external_force(wrench[:3])
        measured = wrench + rng.normal(0.0, config.ft_noise, 6) * (config.ft_noise > 0)
        interface.step(measured)
        out = loop.tick(interface.x_d, interface.rot_d, stiffness)
        f_hat = observer.update(plant.q, plant.qd, out.arm_torque, dt) - measured[:3]
        f_true = plant.contact_force()
        ee_pos, ee_vel, contact_z = out.position, out.twist[:3], f_true[2]
        log["t"][i] = t
        log["x_d"][i] = interface.x_d
        log["xd_d"][i] = interface.xd_d
        log["f_ext_hat"][i] = f_hat
        log["f_contact"][i] = f_true
        log["mode"][i] = int(mode)
        log["admittance_level"][i] = int(buttons.level)
        if progress is not None and (i % 1000 == 0 or i == n - 1):
            progress(i + 1, n)
    metadata = {
        "seed": seed,
        "vicbench": vicbench.__version__,
        "teacher_draw": {
            "stroke_time": teacher.stroke_time,
            "return_time": teacher.return_time,
            "press_force": teacher.press_force,
            "hand_stiffness": teacher.hand_stiffness,
            "hand_damping": teacher.hand_damping,
        },
        "config": to_jsonable(dataclasses.asdict(config)),
        "table_height": plant.table_height,
        "torque_saturation_ticks": loop.controller.saturation_count,
    }
    return Demonstration(**log, metadata=metadata)


def teach(
    out_dir: str | Path,
    n_demos: int = 3,
    seed: int = 0,
    config: TeachingConfig | None = None,
    progress: Callable[[int, int, int, int], None] | None = None,
    overwrite: bool = False,
    workers: int = 1,
) -> list[Path]:
    """Record ``n_demos`` demonstrations (seeds ``seed, seed + 1, ...``) into ``out_dir``.

    ``workers`` > 1 records them in that many processes at once (each demonstration depends on its seed alone,
    so the files are the same bits either way). ``progress(k, n_demos, i, n)``: tick ``i`` of ``n`` of
    demonstration ``k`` (one process), or ``i == n`` as each demonstration is done (several). Nothing is
    written unless every demonstration is recorded.
    """
    if not isinstance(n_demos, int) or isinstance(n_demos, bool) or not 1 <= n_demos <= 100:
        raise ConfigError(f"n_demos: expected an integer in [1, 100], got {n_demos!r}")
    if not isinstance(workers, int) or isinstance(workers, bool) or not 1 <= workers <= 64:
        raise ConfigError(f"workers: expected an integer in [1, 64], got {workers!r}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:  # before any worker starts
        raise ConfigError(f"seed: expected a non-negative integer, got {seed!r}")
    if workers == 1 or n_demos == 1:
        demos = []
        for k in range(n_demos):
            cb = None if progress is None else (lambda i, n, k=k: progress(k, n_demos, i, n))
            demos.append(record_demonstration(seed + k, config, cb))
    else:
        demos = _record_in_processes(n_demos, seed, config, progress, workers)
    return save_demo_set(out_dir, demos, overwrite=overwrite)


def demonstration_job(k: int, seed: int, config: TeachingConfig | None) -> dict[str, Demonstration]:
    """Demonstration ``k`` (seed ``seed + k``) in a worker process: a
    :class:`~vicbench.worker_pool.LocalProcessPool` job."""
    return {"demo": record_demonstration(seed + k, config)}


def _record_in_processes(
    n_demos: int,
    seed: int,
    config: TeachingConfig | None,
    progress: Callable[[int, int, int, int], None] | None,
    workers: int,
) -> list[Demonstration]:
    from vicbench.worker_pool import LocalProcessPool

    done: dict[int, Demonstration] = {}

    def on_done(k: int, row: dict[str, Demonstration]) -> None:
        done[k] = row["demo"]
        if progress is not None:
            n = len(row["demo"].t)
            progress(k, n_demos, n, n)

    def on_crash(k: int, reason: str) -> dict[str, Demonstration]:
        raise VicbenchError(f"teach: the process recording demonstration {k + 1} (seed {seed + k}) died ({reason})")

    LocalProcessPool(min(workers, n_demos)).run(
        list(range(n_demos)),
        demonstration_job,
        (seed, config),
        key=lambda k: f"demonstration {k + 1} (seed {seed + k})",
        on_done=on_done,
        on_crash=on_crash,
    )
    return [done[k] for k in range(n_demos)]
