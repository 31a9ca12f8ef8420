"""A user's env ``params`` and a condition's defaults merge key by key on every path (issue 17, item 1).

Each path: ``vicbench run --env-kwarg params=FILE|{...}``, a suite's ``env_kwargs``, its ``condition_kwargs``,
a sweep's ``env.`` keys and ``gym.make(id, params=...)`` on each registered id. The oracle is the
:class:`~vicbench.envs.params.TableCleaningParams` the environment builds from what it receives.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import pytest
import yaml

import vicbench
from vicbench.benchmark import SuiteConfig, load_suite
from vicbench.benchmark.report import write_config
from vicbench.benchmark.sweep import SweepConfig, expand_sweep
from vicbench.cli import _suite_from_args, build_parser
from vicbench.config_loading import override
from vicbench.envs.params import TableCleaningParams, resolve_params
from vicbench.errors import ConfigError


@pytest.fixture()
def pad60(tmp_path: Path) -> Path:
    path = tmp_path / "pad60.yaml"
    path.write_text("scene: {sponge: {thickness: 0.06}}\nqp: {eps: 0.3}\n")
    return path


def _env_params(kwargs: dict) -> TableCleaningParams:
    return resolve_params(kwargs.get("params"))


def test_cli_env_kwarg_params_file_merges_with_the_disturbed_conditions_defaults(pad60: Path) -> None:
    args = build_parser().parse_args(
        [
            "run",
            "--conditions",
            "nominal,disturbed",
            "--env-kwarg",
            f"params={pad60}",
            "--env-kwarg",
            "decision_every=5",
        ]
    )
    suite = _suite_from_args(args)
    for cond in ("nominal", "disturbed"):
        p = _env_params(suite.kwargs_for(cond))
        assert p.scene.sponge.thickness == 0.06 and p.qp.eps == 0.3, cond
        assert suite.kwargs_for(cond)["decision_every"] == 5
    assert _env_params(suite.kwargs_for("disturbed")).randomize_disturbances is True  # the condition's default
    assert _env_params(suite.kwargs_for("nominal")).randomize_disturbances is False


def test_cli_env_kwarg_inline_params_win_over_the_condition_per_key() -> None:
    args = build_parser().parse_args(
        ["run", "--env-kwarg", "params={randomize_disturbances: false, scene.sponge.thickness: 0.045}"]
    )
    p = _env_params(_suite_from_args(args).kwargs_for("disturbed"))
    assert p.randomize_disturbances is False and p.scene.sponge.thickness == 0.045  # the user's value wins


def test_config_json_records_the_merged_params(tmp_path: Path, pad60: Path) -> None:
    args = build_parser().parse_args(["run", "--env-kwarg", f"params={pad60}"])
    path = write_config(tmp_path, _suite_from_args(args))
    doc = json.loads(path.read_text())
    merged = doc["resolved_env_kwargs"]["disturbed"]["params"]
    assert merged == {"randomize_disturbances": True, "scene.sponge.thickness": 0.06, "qp.eps": 0.3}
    assert doc["suite"]["condition_kwargs"]["disturbed"]["params"] == merged


def test_suite_env_kwargs_params_merge_under_condition_kwargs(tmp_path: Path) -> None:
    doc = {
        "env_kwargs": {"params": {"scene": {"sponge": {"thickness": 0.08}}, "qp.eps": 0.3}},
        "condition_kwargs": {"disturbed": {"params": {"randomize_disturbances": True, "qp.eps": 0.45}}},
    }
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(doc))
    suite = load_suite(path)
    p = _env_params(suite.kwargs_for("disturbed"))
    assert p.scene.sponge.thickness == 0.08  # from env_kwargs
    assert p.randomize_disturbances is True and p.qp.eps == 0.45  # condition_kwargs wins its own keys
    n = _env_params(suite.kwargs_for("nominal"))
    assert n.scene.sponge.thickness == 0.08 and n.qp.eps == 0.3 and not n.randomize_disturbances


def test_condition_kwargs_params_merge_over_an_env_kwargs_params_file(pad60: Path) -> None:
    suite = SuiteConfig(
        env_kwargs={"params": str(pad60)},
        condition_kwargs={"disturbed": {"params": {"scene.sponge.preset": "stiff_pad"}}},
    )
    p = _env_params(suite.kwargs_for("disturbed"))
    assert p.scene.sponge.preset == "stiff_pad" and p.scene.sponge.thickness == 0.06 and p.qp.eps == 0.3
    assert suite.kwargs_for("nominal")["params"] == str(pad60)  # nothing to merge: the path stays a path


def test_sweep_env_keys_merge_with_the_suites_params(pad60: Path) -> None:
    sweep = SweepConfig.from_dict(
        {
            "name": "merge",
            "policies": ["LS"],
            "conditions": ["nominal", "disturbed"],
            "seeds": 1,
            "env_kwargs": {"params": str(pad60)},
            "condition_kwargs": {"disturbed": {"params": {"randomize_disturbances": True}}},
            "grid": {"env.scene.sponge.thickness": [0.02, 0.045]},
        }
    )
    plan = expand_sweep(sweep)
    seen = set()
    for v in plan.conditions:
        p = _env_params(plan.suite.kwargs_for(v.name))
        assert p.scene.sponge.thickness == v.values["env.scene.sponge.thickness"]  # the swept value wins
        assert p.qp.eps == 0.3  # the file's other key survives
        assert p.randomize_disturbances is (v.base == "disturbed")
        seen.add((v.base, p.scene.sponge.thickness))
    assert len(seen) == 4


@pytest.mark.parametrize("env_id", sorted(vicbench.ENV_IDS.values()))
def test_gym_make_params_merge_dotted_and_nested_keys_in_any_order(env_id: str, pad60: Path) -> None:
    for params in (
        {"scene.sponge.preset": "stiff_pad", "scene": {"sponge": {"thickness": 0.06}}},
        {"scene": {"sponge": {"thickness": 0.06}}, "scene.sponge.preset": "stiff_pad"},
    ):
        env = gym.make(env_id, params=params, max_episode_seconds=1.0)
        try:
            p = env.unwrapped.params
            assert p.scene.sponge.preset == "stiff_pad" and p.scene.sponge.thickness == 0.06
            assert p.max_episode_seconds == 1.0
        finally:
            env.close()
    env = gym.make(env_id, params=str(pad60))
    try:
        assert env.unwrapped.params.scene.sponge.thickness == 0.06 and env.unwrapped.params.qp.eps == 0.3
    finally:
        env.close()


def test_merge_params_key_by_key_rules(pad60: Path) -> None:
    from vicbench.config_loading import flatten_overrides, merge_params

    assert merge_params(None, str(pad60)) == str(pad60)
    assert merge_params({"a.b": 1}, None) == {"a.b": 1}
    merged = merge_params(str(pad60), {"scene": {"sponge": {"preset": "soft_foam"}}, "qp.eps": 0.2})
    assert merged == {"scene.sponge.thickness": 0.06, "qp.eps": 0.2, "scene.sponge.preset": "soft_foam"}
    # a group value replaces the base's keys below it
    assert merge_params({"scene.sponge.thickness": 0.06, "qp.eps": 0.2}, {"scene.sponge": {}}) == {
        "scene.sponge.thickness": 0.06,
        "qp.eps": 0.2,
    }  # an empty mapping sets nothing
    full = TableCleaningParams()
    assert merge_params({"qp.eps": 0.2}, full) is full  # a complete params object wins whole
    assert merge_params(full, {"qp.eps": 0.2}).qp.eps == 0.2
    with pytest.raises(ConfigError, match=r"qp\.eps is given twice"):
        flatten_overrides({"qp.eps": 0.1, "qp": {"eps": 0.2}})
    with pytest.raises(ConfigError, match=r"TableCleaningParams\.seedx|unknown key .seedx."):
        override(TableCleaningParams(), {"seedx": 1})
