"""The environment's compiled tick against NumPy oracles, fresh observations, determinism across processes."""

from __future__ import annotations

import copy
import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from helpers import assert_close

import vicbench
from vicbench.control.numpy_impedance import NumpyImpedanceController
from vicbench.control.numpy_observer import NumpyMomentumObserver
from vicbench.envs.disturbances import HumanStop, TableLift
from vicbench.optimize import EnergyTank
from vicbench.robot.ik import TOOL_DOWN

DISTURBED = [
    TableLift(name="lift", at=0.05, amplitude=0.02, speed=0.1),
    HumanStop(name="grab", at=0.1, duration=0.1, axis="y"),
]


def _env(**kw):
    return gym.make(vicbench.ENV_IDS["nominal"], **kw)


def test_tick_equals_the_numpy_controller_and_observer_tick_by_tick():
    """Every tick: the torque the env applied = the NumPy controller at the pre-tick state (1e-12); F_ext_hat =
    the NumPy observer fed the same torque (1e-10 after 300 ticks of integration); reward terms = their formulas."""
    env = _env(disturbances=DISTURBED, max_episode_seconds=0.3, params={"torque_noise": 0.0})
    u = env.unwrapped
    obs, _ = env.reset(seed=3)
    loop = u.loop
    ctrl = loop.controller
    model = ctrl.terms.model
    oracle = NumpyImpedanceController(model, ctrl.params)
    oracle.reset(loop.plant.q)
    observer = NumpyMomentumObserver(model, u.params.observer_gain)
    observer.reset(loop.plant.q, loop.plant.qd)
    rng = np.random.default_rng(0)
    dt = u.params.dt
    for i in range(300):
        q, qd = loop.plant.q, loop.plant.qd
        oracle.q0 = ctrl.q0
        oracle.base.velocity = ctrl.base.velocity.copy()
        k = rng.uniform(200.0, 1000.0, 3)
        want = oracle.compute(q, qd, u.reference.trajectory.mean[i, 0:3], TOOL_DOWN, k)
        obs, _reward, term, trunc, info = env.step(k)
        got = ctrl.last_output()
        assert_close(got.arm_torque, want.arm_torque, rtol=1e-12, what=f"arm torque, tick {i}")
        # The compiled rigid-body terms and the oracle's Pinocchio differ by rounding (1e-15 relative): at the
        # base command's scale (its limit, ~0.5 m/s) that is far below 1e-15 m/s.
        assert_close(got.base_velocity, want.base_velocity, rtol=1e-12, atol=1e-15, what=f"base command, tick {i}")
        f_hat = observer.update(loop.plant.q, loop.plant.qd, got.arm_torque, dt)
        assert_close(obs["force_est"], f_hat, rtol=1e-10, atol=1e-12, what=f"F_ext_hat, tick {i}")
        rec = u.episode_record()
        e = rec.pos[i] - rec.ref_pos[i]
        w = u.params.reward
        assert info["reward_position"] == pytest.approx(-w.position * float(e @ e) / w.position_scale**2, rel=1e-12)
        if term or trunc:
            break
    assert (rec.disturbance >= 0).any() and np.abs(rec.human_force).max() > 0.0  # the disturbances acted


def test_tank_record_is_bit_for_bit_the_energy_tank():
    """The env's tank (kernel) over an episode = :class:`EnergyTank.advance` on the recorded inputs, exactly."""
    env = _env(max_episode_seconds=1.0)
    u = env.unwrapped
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    k_prev = u.action_space.low.copy()
    tank = EnergyTank(u.params.qp)
    for _ in range(1000):
        k = rng.uniform(200.0, 1000.0, 3)
        env.step(k)
    rec = u.episode_record()
    zeta = u.params.qp.damping_ratio
    for i in range(rec.steps):
        d = 2.0 * zeta * np.sqrt(k_prev)
        energy = tank.advance(rec.stiffness[i], rec.pos[i] - rec.ref_pos[i], rec.vel[i], d, u.params.dt)
        assert energy == rec.tank_energy[i], i
        k_prev = rec.stiffness[i]


def test_a_returned_observation_never_changes_afterwards():
    env = _env(max_episode_seconds=0.2, decision_every=5)
    kept = []
    obs, _ = env.reset(seed=0)
    kept.append((obs, copy.deepcopy(obs)))
    for _ in range(20):
        obs, *_ = env.step(np.array([300.0, 400.0, 500.0]))
        kept.append((obs, copy.deepcopy(obs)))
    env.reset(seed=1)
    env.step(np.array([900.0, 900.0, 900.0]))
    for live, frozen in kept:
        for key, value in frozen.items():
            np.testing.assert_array_equal(live[key], value, err_msg=key)
    a, b = kept[-1][0], kept[-2][0]
    assert not any(np.shares_memory(a[key], b[key]) for key in a)
    assert all(v.dtype == np.float64 and v.shape == env.observation_space[key].shape for key, v in a.items())


_EPISODE = """
import json, sys
import gymnasium as gym, numpy as np, vicbench
env = gym.make(vicbench.ENV_IDS["disturbed"], max_episode_seconds=float(sys.argv[1]), decision_every=4)
obs, _ = env.reset(seed=7)
total = 0.0
done = False
while not done:
    obs, r, term, trunc, _ = env.step(np.array([250.0, 600.0, 800.0]))
    total += r
    done = term or trunc
rec = env.unwrapped.episode_record()
print(json.dumps({"reward": total.hex(), "pos": rec.pos.tobytes().hex()[:4000], "force": rec.force_est.sum().hex(),
                  "tank": rec.tank_energy.sum().hex(), "obs": float(obs["pos"].sum()).hex(), "n": rec.steps}))
"""


def test_episodes_are_bit_for_bit_the_same_in_this_and_another_process():
    env = gym.make(vicbench.ENV_IDS["disturbed"], max_episode_seconds=0.6, decision_every=4)
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=7)
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, _ = env.step(np.array([250.0, 600.0, 800.0]))
            total += r
            done = term or trunc
        rec = env.unwrapped.episode_record()
        runs.append(
            {
                "reward": total.hex(),
                "pos": rec.pos.tobytes().hex()[:4000],
                "force": rec.force_est.sum().hex(),
                "tank": rec.tank_energy.sum().hex(),
                "obs": float(obs["pos"].sum()).hex(),
                "n": rec.steps,
            }
        )
    assert runs[0] == runs[1]
    res = subprocess.run([sys.executable, "-c", _EPISODE, "0.6"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1]) == runs[0]


def test_chunked_torque_noise_is_the_per_tick_stream():
    """The env draws its sensor noise 1024 ticks at a time: the same numbers as one draw of 7 per tick."""
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    chunk = a.normal(0.0, 0.02, (1024, 7))
    per_tick = np.array([b.normal(0.0, 0.02, 7) for _ in range(1024)])
    assert chunk.tobytes() == per_tick.tobytes()


def test_record_matrices_hold_exactly_the_declared_fields():
    """``kernels.env_tick.RECORD_COLUMNS`` tiles the two record matrices with the fields of RECORD_FIELDS."""
    from vicbench.episode_record import RECORD_FIELDS
    from vicbench.kernels import env_tick

    assert set(env_tick.RECORD_COLUMNS) == {f.name for f in RECORD_FIELDS}
    used = {"f": [], "i": []}
    for f in RECORD_FIELDS:
        matrix, col, width = env_tick.RECORD_COLUMNS[f.name]
        assert (matrix == "f") == (f.kind == "f"), f.name
        assert f.shape == (() if width == 0 else (width,)), f.name
        used[matrix] += list(range(col, col + max(width, 1)))
    assert sorted(used["f"]) == list(range(env_tick.R_SIZE))
    assert sorted(used["i"]) == list(range(env_tick.RI_SIZE))


def test_the_contact_force_kernel_is_the_plants_numpy_readout_bit_for_bit():
    """On random contact sets (1-8 contacts, any efc addresses, some excluded (-1), forces over 6 decades) and
    along an episode."""
    from vicbench.kernels.env_tick import contact_force

    rng = np.random.default_rng(0)
    three = np.arange(3)
    out = np.empty(3)
    for _ in range(2000):
        n = int(rng.integers(1, 9))
        efc = rng.normal(size=60) * 10 ** rng.uniform(-3, 3, 60)
        address = rng.choice(np.arange(0, 57, 3), n, replace=False).astype(np.int32)
        address[rng.uniform(size=n) < 0.2] = -1  # contacts beyond the margin: in the list, not constrained
        frame = rng.normal(size=(n, 9))
        kept = address >= 0
        oracle = -(efc[address[kept, None] + three][:, :, None] * frame[kept].reshape(-1, 3, 3)).sum(axis=(0, 1))
        if not kept.any():
            oracle = np.zeros(3)
        contact_force(efc, address, frame, n, out)
        assert out.tobytes() == oracle.tobytes()
    contact_force(efc, address, frame, 0, out)
    assert out.tolist() == [0.0, 0.0, 0.0]
    env = _env(max_episode_seconds=2.0)
    env.reset(seed=0)
    plant = env.unwrapped.loop.plant
    touched = 0
    for _ in range(2000):
        _, _, term, trunc, info = env.step(env.unwrapped.action_space.low)
        assert info["contact_force"].tobytes() == plant.contact_force().tobytes()
        touched += info["in_contact"]
        if term or trunc:
            break
    assert touched > 100


@pytest.mark.parametrize(("policy", "every"), [("OS", 1), ("HS", 20)])
def test_the_compiled_tick_loop_is_the_per_tick_path_bit_for_bit(policy, every):
    """Undisturbed ticks run in one compiled call (``kernels.env_tick.run_ticks``), ticks where a disturbance
    acts one by one through Python. A lift of 0 m changes no command, so the episode with it (its window on
    the per-tick path) must equal the one without (all on the compiled loop), every tick, bit for bit."""
    from vicbench.envs.disturbances import TableLift
    from vicbench.episode_record import RECORD_FIELDS
    from vicbench.kernels import mujoco_api
    from vicbench.policies import make_policy

    assert mujoco_api.DATA_LAYOUT is not None, "the compiled loop is not available here: nothing to compare"

    def episode(disturbances):
        env = _env(disturbances=disturbances, max_episode_seconds=4.0, decision_every=every)
        policy_ = make_policy(policy, env.unwrapped)
        obs, _ = env.reset(seed=2)
        policy_.reset(seed=2)
        rewards, done = [], False
        while not done:
            obs, reward, term, trunc, _ = env.step(policy_.act(obs))
            rewards.append(reward)
            done = term or trunc
        return np.array(rewards), env.unwrapped.episode_record()

    lift = TableLift(name="nothing", phase=0, delay=0.5, amplitude=0.0, speed=0.1, hold=1.0)
    (r_fast, fast), (r_mixed, mixed) = episode([]), episode([lift])
    assert (mixed.disturbance >= 0).sum() > 500 and (mixed.disturbance < 0).sum() > 500  # both paths ran
    assert np.array_equal(r_fast, r_mixed)
    for field in RECORD_FIELDS:
        if field.name not in ("disturbance", "human_force"):  # the lift is in the schedule (its force is -0.0)
            assert np.array_equal(getattr(fast, field.name), getattr(mixed, field.name)), field.name


def test_a_safety_stop_inside_the_compiled_loop_is_the_per_tick_paths():
    """HS against F_max,z = 25 N stops at its first press: on the compiled loop (no disturbance) and on the
    per-tick path (a 0 m lift over the whole task), at the same tick, for the same reason, with the same record
    (the noisy sensors on, so the noise rows line up too)."""
    from vicbench.envs.disturbances import TableLift
    from vicbench.policies import make_policy

    def episode(disturbances):
        params = {"qp": {"F_max": [40.0, 40.0, 25.0]}, "torque_noise": 0.05}
        env = _env(disturbances=disturbances, params=params, decision_every=7)
        policy = make_policy("HS", env.unwrapped)
        obs, _ = env.reset(seed=4)
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(policy.act(obs))
            done = term or trunc
        return env.unwrapped.episode_record(), info

    lift = TableLift(name="nothing", at=0.0, amplitude=0.0, speed=0.1, hold=60.0)
    (fast, info_fast), (slow, info_slow) = episode([]), episode([lift])
    assert fast.safety_stop and fast.stop_reason == "force_limit_z" and (slow.disturbance >= 0).all()
    assert (fast.stop_time, fast.stop_reason, fast.steps) == (slow.stop_time, slow.stop_reason, slow.steps)
    assert info_fast["ticks"] == info_slow["ticks"]
    for name in ("force_true", "force_est", "pos", "tank_energy"):
        assert np.array_equal(getattr(fast, name), getattr(slow, name)), name


def test_the_run_pack_is_run_ticks_signature_and_its_accessors_read_the_same_memory():
    """``RUN_TICKS_PACK`` names run_ticks's episode-constant parameters in its order (``run_packed`` passes
    entry ``i`` to parameter ``i``); ``pack`` refuses a value of the wrong kind, and the accessors see the
    packed arrays themselves (a write through one shows in the original)."""
    import inspect

    import numba

    from vicbench.kernels import env_tick as tick
    from vicbench.kernels import packed

    per_call = {"noise", "noise_row", "k", "i0", "n", "result", "a", "obs"}
    params = [p for p in inspect.signature(tick.run_ticks.py_func).parameters if p not in per_call]
    assert [entry[0] for entry in tick.RUN_TICKS_PACK] == params
    packed_params = list(inspect.signature(tick.run_packed.py_func).parameters)
    assert packed_params == ["addr", "shape", "ints", "floats", *[p for p in inspect.signature(
        tick.run_ticks.py_func).parameters if p in per_call]]  # fmt: skip

    schema = (("a", "f8", 2), ("b", "i8", 1), ("c", "int"), ("d", "float"), ("e", "bool"), ("f", "f8", 3))
    a = np.arange(6.0).reshape(2, 3)
    b = np.arange(4, dtype=np.int64)
    f = np.zeros((2, 2, 2))
    p = packed.pack(schema, (a, b, 7, 2.5, True, f))

    @numba.njit(cache=False)
    def touch(addr, shape, ints, floats):
        x = packed.f64_2(addr[0], shape[0])
        y = packed.i64_1(addr[1], shape[1])
        z = packed.f64_3(addr[5], shape[5])
        x[1, 2] = -1.0
        y[3] = 99
        z[1, 1, 1] = float(ints[2]) + floats[3] + ints[4]
        return x.shape[0] * 10 + x.shape[1]

    assert touch(*p.args()) == 23
    assert a[1, 2] == -1.0 and b[3] == 99 and f[1, 1, 1] == 10.5
    with pytest.raises(ValueError, match="a must be a f8 2-D array"):
        packed.pack(schema, (a.astype(np.float32), b, 7, 2.5, True, f))
    with pytest.raises(ValueError, match="must be C-contiguous"):
        packed.pack(schema, (np.zeros((3, 4))[:, ::2], b, 7, 2.5, True, f))
    with pytest.raises(ValueError, match="c must be an integer"):
        packed.pack(schema, (a, b, 7.0, 2.5, True, f))
    with pytest.raises(ValueError, match="e must be a bool"):
        packed.pack(schema, (a, b, 7, 2.5, 1, f))
    with pytest.raises(ValueError, match="5 values for a schema of 6"):
        packed.pack(schema, (a, b, 7, 2.5, True))


@pytest.mark.parametrize("every", [1, 7])
def test_the_one_call_step_returns_what_the_general_path_returns(every):
    """``env.step`` runs an undisturbed decision in one compiled call; the general path (begin, ticks, end:
    the dm_control Task's) is its oracle. Random actions, many of them clipped, a read-only one, a list, the
    sensor noise on (its 1024-tick chunks crossed), a last decision cut by the episode's end: the same
    observations (bytes), rewards (values and types), flags, info (keys, types, values), clip count, record."""
    from vicbench.episode_record import RECORD_FIELDS

    def run(fast: bool):
        env = _env(max_episode_seconds=1.5, decision_every=every)
        u = env.unwrapped
        if not fast:
            u._undisturbed_for = lambda n: False  # every decision through begin / run_ticks / end
        rng = np.random.default_rng(3)
        obs, _ = env.reset(seed=1)
        out, done, step = [], False, 0
        while not done:
            a = rng.uniform(0.0, 2500.0, 3)
            if step % 5 == 1:
                a.flags.writeable = False
            action = a.tolist() if step % 7 == 3 else a
            obs, reward, term, trunc, info = env.step(action)
            out.append((obs, reward, term, trunc, info))
            done = term or trunc
            step += 1
        return out, u.episode_record(), info["clipped_actions"]

    (fast, fast_rec, fast_clipped), (slow, slow_rec, slow_clipped) = run(True), run(False)
    assert len(fast) == len(slow) and fast_clipped == slow_clipped > 0
    for (o1, r1, t1, u1, i1), (o2, r2, t2, u2, i2) in zip(fast, slow, strict=True):
        assert o1.keys() == o2.keys() and all(o1[k].tobytes() == o2[k].tobytes() for k in o1)
        assert type(r1) is type(r2) and r1 == r2 and (t1, u1) == (t2, u2)
        assert list(i1) == list(i2)
        for key in i1:
            assert type(i1[key]) is type(i2[key]), key
            assert np.array_equal(i1[key], i2[key]), key
    for field in RECORD_FIELDS:
        assert np.array_equal(getattr(fast_rec, field.name), getattr(slow_rec, field.name)), field.name
