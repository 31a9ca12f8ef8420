"""Suite configuration: YAML loading, validation with named keys, the shipped suites, tasks."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest
from helpers import JUNK
from hypothesis import given, settings
from hypothesis import strategies as st

from vicbench.benchmark import DEFAULT_ENV_IDS, PolicySpec, SuiteConfig, builtin_suites, load_suite
from vicbench.benchmark.episode_task import EpisodeTask, suite_tasks
from vicbench.benchmark.suite import builtin_suite_path
from vicbench.config_loading import from_mapping
from vicbench.errors import ConfigError, VicbenchError


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "suite.yaml"
    path.write_text(text)
    return path


def test_default_suite_is_ls_hs_os_by_nominal_disturbed_by_three_seeds() -> None:
    suite = load_suite("default")
    assert [p.label for p in suite.policies] == ["LS", "HS", "OS"]
    assert suite.policy("OS").params == {"solver": "exact"}
    assert suite.conditions == ("nominal", "disturbed")
    assert suite.seeds == (0, 1, 2)
    assert suite.env_id("disturbed") == DEFAULT_ENV_IDS["disturbed"]
    assert len(suite_tasks(suite)) == 18


def test_smoke_suite_has_short_episodes() -> None:
    suite = load_suite("smoke")
    assert set(builtin_suites()) >= {"default", "smoke"}
    assert suite.kwargs_for("nominal")["max_episode_seconds"] <= 10.0
    assert len(suite.seeds) == 1


def test_yaml_with_seeds_list_policy_params_env_ids_and_condition_kwargs(tmp_path: Path) -> None:
    suite = load_suite(
        _write(
            tmp_path,
            """
            name: mine
            policies:
              - LS
              - {name: OS, params: {solver: qpsolvers}, label: OS-ref}
              - pkg.mod:MyPolicy
            conditions: [nominal, windy]
            seeds: [4, 7]
            env_kwargs: {decision_every: 5}
            condition_kwargs: {windy: {decision_every: 2, gust: 1.5}}
            env_ids: {windy: "mymod:My/Windy-v0"}
            workers: 2
            """,
        )
    )
    assert [p.label for p in suite.policies] == ["LS", "OS-ref", "MyPolicy"]
    assert suite.seeds == (4, 7)
    assert suite.kwargs_for("windy") == {"decision_every": 2, "gust": 1.5}
    assert suite.kwargs_for("nominal") == {"decision_every": 5}
    assert suite.env_id("windy") == "mymod:My/Windy-v0"
    assert from_mapping(SuiteConfig, suite.to_dict()) == suite


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("polices: [LS]", "unknown key 'polices'; valid keys: name, description, policies"),
        ("policies: [{name: LS, param: {}}]", "policies\\[\\]: unknown key 'param'; valid keys: name, params, label"),
        ("conditions: [nominal, rainy]", "unknown condition 'rainy'; known: nominal, disturbed"),
        ("seeds: 0", "seeds: N = 0 must be >= 1"),
        ("seeds: [1, 1]", "duplicate seeds"),
        ("seeds: [-1]", "every seed must be an integer >= 0"),
        ("policies: [LS, LS]", "duplicate label\\(s\\) \\['LS'\\]"),
        ("workers: 0", "workers: expected an integer >= 1, got 0"),
        ("start_method: fork", "start_method: 'fork' is not one of spawn, forkserver"),
        ("condition_kwargs: {rainy: {}}", "condition_kwargs: unknown condition 'rainy'"),
        ("policies: [{name: LS, label: 'a b'}]", "is not a valid label"),
        ("env_kwargs: [1, 2]", "env_kwargs: expected a mapping"),
    ],
)
def test_bad_suites_are_rejected_naming_the_field(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_suite(_write(tmp_path, text))


def test_missing_suite_and_bad_yaml(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no built-in suite 'nosuch'; built-ins: default"):
        load_suite("nosuch")
    with pytest.raises(ConfigError, match="not found"):
        load_suite(tmp_path / "absent.yaml")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_suite(_write(tmp_path, "policies: [LS"))


def test_task_keys_and_fingerprints() -> None:
    suite = SuiteConfig(policies=(PolicySpec("OS", {"solver": "exact"}),), seeds=2, conditions=("nominal",))
    tasks = suite_tasks(suite)
    assert [t.key for t in tasks] == ["OS__nominal__0", "OS__nominal__1"]
    assert tasks[0].fingerprint() != tasks[1].fingerprint()
    other = suite.replace(policies=(PolicySpec("OS", {"solver": "qpsolvers"}),))
    assert suite_tasks(other)[0].fingerprint() != tasks[0].fingerprint()
    relabelled = suite.replace(policies=(PolicySpec("OS", {"solver": "exact"}, label="X"),))
    assert suite_tasks(relabelled)[0].fingerprint() == tasks[0].fingerprint()  # label is presentation only
    assert EpisodeTask.from_dict(tasks[0].to_dict()) == tasks[0]


@pytest.mark.parametrize("kind", ["file", "folder"])
def test_a_default_file_or_folder_in_the_cwd_does_not_shadow_the_builtin_suite(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, kind: str
) -> None:
    monkeypatch.chdir(tmp_path)
    if kind == "file":
        (tmp_path / "default").write_text("not: a suite\n")
    else:
        (tmp_path / "default").mkdir()
    assert load_suite("default") == load_suite(builtin_suite_path("default"))


def test_the_suite_fields_are_type_checked() -> None:
    with pytest.raises(ConfigError, match="figures: expected a bool"):
        from_mapping(SuiteConfig, {"figures": "false"})


def test_an_empty_suite_file_is_an_error_not_other_defaults(tmp_path: Path) -> None:
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match=r"empty\.yaml.*the file is empty"):
        load_suite(empty)


SUITE_KEYS = [f.name for f in dataclasses.fields(SuiteConfig)]


@settings(max_examples=300, deadline=None)
@given(values=st.dictionaries(st.sampled_from(SUITE_KEYS), JUNK, min_size=1, max_size=3))
def test_fuzz_malformed_suites_fail_with_a_vicbench_error_naming_a_field(values: dict[str, Any]) -> None:
    try:
        from_mapping(SuiteConfig, values)
    except VicbenchError as exc:
        message = str(exc)
        assert any(k in message for k in values), f"{message!r} names none of {sorted(values)}"
