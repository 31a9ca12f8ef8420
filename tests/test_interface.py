"""The environment's declared interface (envs/interface.py, episode_record.RECORD_FIELDS) is what the code does."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import vicbench
from vicbench.benchmark import DEFAULT_ENV_IDS
from vicbench.envs.interface import (
    CONDITIONS,
    OBSERVATION,
    SafetySignal,
    conditions_markdown,
    env_ids,
    observation_bounds,
    observation_markdown,
    rl_scales,
)
from vicbench.envs.params import TableCleaningParams
from vicbench.episode_record import ARRAY_FIELDS, RECORD_FIELDS, EpisodeRecord, allocate_record, record_markdown
from vicbench.errors import ConfigError, DataFormatError
from vicbench.optimize import DampingModel
from vicbench.policies import make_policy
from vicbench.rl import OBS_SCALES, make_rl_env, rl_observation_vector

ENVIRONMENTS_DOC = (Path(__file__).resolve().parents[1] / "docs/environments.md").read_text()


def _doc_block(tag: str) -> str:
    start = ENVIRONMENTS_DOC.index(f"<!-- {tag} table")
    end = ENVIRONMENTS_DOC.index(f"<!-- end of {tag} table -->")
    return ENVIRONMENTS_DOC[ENVIRONMENTS_DOC.index("\n", start) + 1 : end].strip()


@pytest.mark.parametrize(
    ("tag", "generate"),
    [("observation", observation_markdown), ("conditions", conditions_markdown), ("record", record_markdown)],
)
def test_environments_doc_tables_are_the_generated_ones(tag, generate) -> None:
    assert _doc_block(tag) == generate().strip()


def test_conditions_drive_the_registered_ids_everywhere() -> None:
    assert vicbench.ENV_IDS == env_ids() == DEFAULT_ENV_IDS
    for c in CONDITIONS:
        assert c.env_id in gym.registry and gym.registry[c.env_id].kwargs == {"condition": c.name}
    with pytest.raises(ConfigError, match="condition"):
        gym.make(vicbench.ENV_IDS["nominal"], condition="windy")


def test_the_observation_is_the_declared_one_over_an_episode() -> None:
    env = gym.make(vicbench.ENV_IDS["disturbed"], max_episode_seconds=0.2, decision_every=10)
    params = env.unwrapped.params
    reference = env.unwrapped.reference
    bounds = observation_bounds(
        params,
        len(reference.windows),
        reference_mean=reference.trajectory.mean,
        reference_force_std=reference.force_std,
        episode_ticks=200,  # max_episode_seconds = 0.2 s of 1 ms ticks
    )
    space = env.observation_space
    # physical bounds where they exist: the reference grid the env reads, the episode's length
    np.testing.assert_array_equal(space["ref_force"].high, reference.trajectory.f_d.max(axis=0))
    np.testing.assert_array_equal(space["ref_pos"].low, reference.trajectory.x_d.min(axis=0))
    np.testing.assert_array_equal(space["ref_force_std"].low, reference.force_std.min(axis=0))
    assert space["time"].high[0] == pytest.approx(0.2, abs=1e-12)
    for key in ("ref_pos", "ref_vel", "ref_force", "ref_force_std", "time"):
        assert np.all(np.isfinite(space[key].low)) and np.all(np.isfinite(space[key].high)), key
    for name, (shape, low, high) in bounds.items():
        np.testing.assert_array_equal(space[name].low, low)
        np.testing.assert_array_equal(space[name].high, high)
        assert space[name].shape == shape and space[name].dtype == np.float64
    np.testing.assert_array_equal(bounds["stiffness_prev"][1], params.qp.k_min)
    policy = make_policy("OS", env)
    obs, _ = env.reset(seed=0)
    done = False
    while True:
        assert list(obs) == [o.name for o in OBSERVATION], "keys, in the declared order"
        for o in OBSERVATION:
            assert obs[o.name].shape == o.shape and obs[o.name].dtype == np.float64, o.name
            _, low, high = bounds[o.name]
            assert np.all(low <= obs[o.name]) and np.all(obs[o.name] <= high), o.name
        if done:
            break
        obs, _, terminated, truncated, _ = env.step(policy.act(obs))
        done = terminated or truncated


def test_rl_scaling_comes_from_the_declaration() -> None:
    assert OBS_SCALES == rl_scales()
    assert list(OBS_SCALES) == [o.name for o in OBSERVATION if o.rl_scale is not None]
    excluded = [o.name for o in OBSERVATION if o.rl_scale is None]
    assert excluded == ["damping_prev", "damping_force_prev"], "a key left out of the RL vector says why"
    env = make_rl_env("nominal", max_episode_seconds=0.1)
    obs, _ = env.unwrapped.reset(seed=0)
    vec = rl_observation_vector(obs)
    expected = np.concatenate([obs[o.name] / o.rl_scale for o in OBSERVATION if o.rl_scale is not None])
    np.testing.assert_array_equal(vec, expected.astype(np.float32))
    assert env.observation_space.shape == vec.shape


def test_record_fields_drive_allocation_validation_and_the_file_header(tmp_path) -> None:
    assert list(ARRAY_FIELDS) == [f.name for f in RECORD_FIELDS]
    arrays = allocate_record(4)
    for f in RECORD_FIELDS:
        assert arrays[f.name].shape == (4, *f.shape) and arrays[f.name].dtype.kind == f.kind
        assert np.all(arrays[f.name] == f.fill)
    env = gym.make(vicbench.ENV_IDS["nominal"], max_episode_seconds=0.05)
    env.reset(seed=0)
    env.step(np.full(3, 300.0))
    record = env.unwrapped.episode_record()
    assert list(env.unwrapped._record_arrays(1)) == [f.name for f in RECORD_FIELDS]  # the record matrices, by field
    record.save(tmp_path / "r.npz")
    loaded = EpisodeRecord.load(tmp_path / "r.npz")
    for f in RECORD_FIELDS:
        np.testing.assert_array_equal(getattr(loaded, f.name), getattr(record, f.name))
    with np.load(tmp_path / "r.npz") as z:
        assert '"units"' in str(z["__header__"])
    bad = dict(arrays)
    bad["pos"] = np.zeros((4, 2))
    with pytest.raises(DataFormatError, match=r"EpisodeRecord\.pos: expected shape"):
        EpisodeRecord(**bad)


def test_string_options_are_enums_that_accept_their_strings() -> None:
    p = TableCleaningParams(safety_signal="true", tank_damping="applied")
    assert p.safety_signal is SafetySignal.TRUE and p.tank_damping is DampingModel.APPLIED
    assert p.safety_signal == "true" and TableCleaningParams().tank_damping == "eq16"
    assert TableCleaningParams(tank_damping=DampingModel.APPLIED) == p.__class__(tank_damping="applied")
    with pytest.raises(
        ConfigError, match=r"TableCleaningParams\.safety_signal: 'measured' is not one of 'estimate', 'true'"
    ):
        TableCleaningParams(safety_signal="measured")
    with pytest.raises(ConfigError, match=r"tank_damping: 'ott' is not one of 'eq16', 'applied'"):
        TableCleaningParams(tank_damping="ott")
    env = gym.make(vicbench.ENV_IDS["nominal"], max_episode_seconds=0.05)
    assert make_policy("OS", env, damping="applied").damping is DampingModel.APPLIED
    with pytest.raises(ConfigError, match="OS: damping"):
        make_policy("OS", env, damping="ott")


def test_one_definition_of_the_contact_phases() -> None:
    from vicbench.cleaning_task import is_contact_phase
    from vicbench.metrics.sampling import contact_mask

    phases = np.array([-1, 0, 1, 2, 3, 10, 11])
    np.testing.assert_array_equal(is_contact_phase(phases), [False, True, False, True, False, True, False])
    assert [is_contact_phase(int(p)) for p in phases] == is_contact_phase(phases).tolist()
    record = EpisodeRecord(**{**allocate_record(len(phases)), "phase": phases})
    np.testing.assert_array_equal(contact_mask(record), is_contact_phase(phases))


def test_the_declared_env_kwargs_are_the_environments_keyword_arguments():
    import inspect

    from vicbench.envs.interface import ENV_KWARGS
    from vicbench.envs.table_cleaning import TableCleaningEnv

    names = [n for n in inspect.signature(TableCleaningEnv.__init__).parameters if n not in ("self", "condition")]
    assert tuple(names) == ENV_KWARGS
