"""Random disturbance programs: seeded, valid, within the documented ranges, usable as an env id."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import vicbench
from vicbench.envs.disturbances import HumanStop, TableLift, TableShake, disturbance_from_mapping
from vicbench.envs.random_program import RandomProgramRanges, draw_program
from vicbench.errors import ConfigError


@pytest.fixture(scope="module")
def env():
    e = gym.make(vicbench.ENV_IDS["random"], max_episode_seconds=0.05)
    yield e
    e.close()


def _as_mapping(spec):
    return {"type": spec.type, **dataclasses.asdict(spec)}


def test_same_seed_same_program_and_seeds_differ(env):
    windows = list(env.unwrapped.reference.windows)
    assert draw_program(7, windows) == draw_program(7, windows)
    programs = {draw_program(s, windows) for s in range(40)}
    assert len(programs) == 40
    env.reset(seed=3)
    first = [d.describe() for d in env.unwrapped.schedule.scheduled]
    env.reset(seed=4)
    env.reset(seed=3)
    assert [d.describe() for d in env.unwrapped.schedule.scheduled] == first
    assert env.unwrapped.episode_record().disturbance_windows == tuple(first)


def test_every_drawn_program_validates_and_stays_in_the_documented_ranges(env):
    windows = list(env.unwrapped.reference.windows)
    r = RandomProgramRanges()
    kinds = set()
    for seed in range(300):
        program = draw_program(seed, windows)
        assert 1 <= len(program) <= r.max_count
        phases = [d.phase for d in program]
        assert len(set(phases)) == len(phases) and phases == sorted(phases)
        for spec in program:
            assert disturbance_from_mapping(_as_mapping(spec)) == spec  # the spec schema accepts it
            spec.schedule(windows, None)  # its phase exists
            t0, t1 = windows[spec.phase]
            assert r.delay[0] <= spec.delay <= max(r.delay[0], min(r.delay[1], r.delay_fraction * (t1 - t0)))
            kinds.add(spec.type)
            if isinstance(spec, TableLift):
                assert spec.phase % 2 == 0
                assert r.lift_amplitude[0] <= spec.amplitude <= r.lift_amplitude[1]
                assert r.lift_speed[0] <= spec.speed <= r.lift_speed[1]
                assert r.lift_hold[0] <= spec.hold <= r.lift_hold[1]
            elif isinstance(spec, TableShake):
                assert spec.phase % 2 == 0
                assert r.shake_amplitude[0] <= spec.amplitude <= r.shake_amplitude[1]
                assert r.shake_frequency[0] <= spec.frequency <= r.shake_frequency[1]
                assert r.shake_duration[0] <= spec.duration <= r.shake_duration[1]
            else:
                assert isinstance(spec, HumanStop) and spec.axis in r.stop_axes
                assert r.stop_duration[0] <= spec.duration <= r.stop_duration[1]
    assert kinds == {"table_lift", "table_shake", "human_stop"}


def test_random_env_passes_the_gymnasium_checker_and_disturbs_the_table():
    check_env(gym.make(vicbench.ENV_IDS["random"], max_episode_seconds=0.05).unwrapped, skip_render_check=True)
    env = gym.make("vicbench/TableCleaning-v0", disturbances="random", max_episode_seconds=0.05)
    for seed in range(20):
        env.reset(seed=seed)
        lifts = [d for d in env.unwrapped.disturbance_specs if d.type != "human_stop"]
        if lifts:
            sched = lifts[0].schedule(list(env.unwrapped.reference.windows), None)
            t = np.linspace(sched.t0, sched.t1, 50)
            assert max(sched.table_offset(float(x)) for x in t) > 0.0
            return
    pytest.fail("no table motion in 20 random programs")


def test_bad_ranges_raise_config_errors_naming_the_field():
    with pytest.raises(ConfigError, match="max_count"):
        RandomProgramRanges(max_count=0)
    with pytest.raises(ConfigError, match="lift_amplitude"):
        RandomProgramRanges(lift_amplitude=(0.2, 0.1))
    with pytest.raises(ConfigError, match="kinds"):
        RandomProgramRanges(kinds=("earthquake",))
    with pytest.raises(ConfigError, match="rng"):
        draw_program("seed", [(0.0, 1.0)])  # type: ignore[arg-type]
