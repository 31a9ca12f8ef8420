"""Sweeps in YAML: expansion (grids, seeded draws, stable keys), validation naming the field, grouped summary,
figure, resume refusing a changed sweep unless extended."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from fakes.cleaning_env import fake_env_ids
from hypothesis import given, settings
from hypothesis import strategies as st

import vicbench.benchmark.episode_task
from vicbench.benchmark import read_episodes_csv
from vicbench.benchmark.sweep import SweepConfig, load_sweep, run_sweep
from vicbench.benchmark.sweep.plan import episode_key, expand_sweep
from vicbench.config_loading import override
from vicbench.envs.disturbances import disturbance_from_mapping, paper_disturbances
from vicbench.envs.params import TableCleaningParams
from vicbench.errors import ConfigError

WALL_CLOCK = ["wall_s", "ticks_per_s"]
REAL = "configs/sweeps/os_weights.yaml"


def fake_sweep(**changes) -> dict:
    """A sweep over the fake env: OS force weight x table lift (kwarg) x seeded k_max draws."""
    doc = {
        "name": "fake-sweep",
        "policies": ["OS", "LS"],
        "conditions": ["nominal", "disturbed"],
        "seeds": 2,
        "env_ids": fake_env_ids(),
        "grid": {"policy.OS.Q": [800.0, 3200.0], "kwarg.lift": [0.03, 0.06]},
        "random": {"seed": 7, "draws": 2, "params": {"policy.OS.k_max": {"uniform": [600.0, 1000.0]}}},
        "figure": {"metric": "force_rmse_z", "param": "policy.OS.Q"},
    }
    doc.update(changes)
    return doc


def test_a_sweep_expands_into_crossed_grids_and_reproducible_seeded_draws() -> None:
    sweep = SweepConfig.from_dict(fake_sweep())
    plan = expand_sweep(sweep)
    os_variants = [v for v in plan.policies if v.base == "OS"]
    assert len(os_variants) == 2 * 2 and [v.name for v in plan.policies if v.base == "LS"] == ["LS"]
    k_max = sorted({v.values["policy.OS.k_max"] for v in os_variants})
    assert len(k_max) == 2 and all(600.0 <= k <= 1000.0 for k in k_max)
    assert {v.values["policy.OS.Q"] for v in os_variants} == {800.0, 3200.0}
    assert len(plan.conditions) == 2 * 2  # each condition x lift
    assert len(plan.episodes) == (4 + 1) * 4 * 2
    for e in plan.episodes:  # every episode carries its values, in its task
        if e.task.policy.name == "OS":
            assert e.task.policy.params["Q"] == e.values["policy.OS.Q"]
            assert e.task.policy.params["k_max"] == e.values["policy.OS.k_max"]
        assert e.task.env_kwargs["lift"] == e.values["kwarg.lift"]
    keys = [e.key for e in plan.episodes]
    assert len(set(keys)) == len(keys)
    again = expand_sweep(SweepConfig.from_dict(fake_sweep()))
    assert [e.key for e in again.episodes] == keys  # stable
    other_seed = expand_sweep(SweepConfig.from_dict(fake_sweep(random={**fake_sweep()["random"], "seed": 8})))
    assert {v.values["policy.OS.k_max"] for v in other_seed.policies if v.base == "OS"}.isdisjoint(k_max)
    more = expand_sweep(SweepConfig.from_dict(fake_sweep(random={**fake_sweep()["random"], "draws": 3})))
    assert {v.name for v in plan.policies} < {v.name for v in more.policies}  # more draws only add variants


def test_episode_key_covers_policy_env_program_seed_and_version(monkeypatch: pytest.MonkeyPatch) -> None:
    plan = expand_sweep(load_sweep(REAL))
    task = plan.episodes[0].task
    key = episode_key(task)
    variants = [
        dataclasses.replace(task, seed=task.seed + 1),
        dataclasses.replace(task, env_id="vicbench/TableCleaning-v0"),
        dataclasses.replace(task, env_kwargs={**task.env_kwargs, "decision_every": 20}),
        dataclasses.replace(task, policy=task.policy.__class__("OS", {"Q": 1.0})),
    ]
    prog = [dict(d) for d in task.env_kwargs["disturbances"]]
    prog[1] = {**prog[1], "speed": 0.1}
    variants.append(dataclasses.replace(task, env_kwargs={**task.env_kwargs, "disturbances": prog}))
    keys = {episode_key(t) for t in variants}
    assert key not in keys and len(keys) == len(variants)
    monkeypatch.setattr(vicbench.benchmark.episode_task, "__version__", "99.0")
    assert episode_key(dataclasses.replace(task)) != key


def test_the_shipped_sweep_sets_env_params_and_the_disturbance_program() -> None:
    plan = expand_sweep(load_sweep(REAL))
    assert {a.key for a in plan.sweep.axes} == {
        "policy.OS.Q",
        "env.qp.eps",
        "disturbance.1_slow_lift.amplitude",
        "policy.OS.k_max",
    }
    for v in plan.conditions:
        kw = plan.suite.kwargs_for(v.name)
        assert kw["params"]["qp.eps"] == v.values["env.qp.eps"]
        program = [disturbance_from_mapping(d) for d in kw["disturbances"]]
        assert program[0].amplitude == v.values["disturbance.1_slow_lift.amplitude"]
        assert program[1:] == list(paper_disturbances()[1:])  # the rest of the paper program untouched


def test_sponge_presets_are_swept_as_an_env_parameter() -> None:
    plan = expand_sweep(load_sweep("configs/sweeps/sponge_presets.yaml"))
    presets = [v.values["env.scene.sponge.preset"] for v in plan.conditions]
    assert presets == ["sponge", "stiff_pad", "soft_foam"] and len(plan.episodes) == 3 * 3 * 3
    for v in plan.conditions:
        params = override(TableCleaningParams(), plan.suite.kwargs_for(v.name)["params"])
        assert params.scene.sponge.preset == v.values["env.scene.sponge.preset"]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"grid": {"polcy.OS.Q": [1.0]}}, r"grid\.polcy\.OS\.Q: unknown target 'polcy'"),
        ({"grid": {"policy.XX.Q": [1.0]}}, r"grid\.policy\.XX\.Q: no policy labelled 'XX'"),
        ({"grid": {"policy.OS.Qq": [1.0]}}, r"grid\.policy\.OS\.Qq: OS has no parameter 'Qq'"),
        ({"grid": {"policy.OS.R": [0.0]}}, r"grid\.policy\.OS\.R = 0\.0: .*R"),
        ({"grid": {"policy.OS.Q": []}}, r"grid\.policy\.OS\.Q: expected a non-empty list"),
        ({"grid": {"policy.OS.Q": [1.0, 1.0]}}, r"grid\.policy\.OS\.Q: duplicate values"),
        (
            {"grid": {"env.qp.epss": [0.1]}},
            r"grid\.env\.qp\.epss: 'qp\.epss' is not an env parameter; valid keys under qp",
        ),
        ({"grid": {"env.qp.eps": [-1.0]}}, r"grid\.env\.qp\.eps = -1\.0: .*eps"),
        (
            {"grid": {"disturbance.9_quake.amplitude": [0.1]}},
            r"disturbance\.9_quake\.amplitude: no disturbance '9_quake'",
        ),
        ({"grid": {"disturbance.1_slow_lift.amp": [0.1]}}, r"disturbance\.1_slow_lift\.amp = 0\.1: .*amp"),
        (
            {"random": {"draws": 0, "params": {"policy.OS.Q": {"uniform": [1, 2]}}}},
            r"random\.draws: expected an integer >= 1",
        ),
        (
            {"random": {"params": {"policy.OS.Q": {"normal": [1, 2]}}}},
            r"random\.params\.policy\.OS\.Q: unknown distribution 'normal'",
        ),
        (
            {"random": {"params": {"policy.OS.Q": {"uniform": [2, 1]}}}},
            r"random\.params\.policy\.OS\.Q\.uniform: expected finite low < high",
        ),
        ({"random": {"params": {"policy.OS.Q": {"loguniform": [0, 1]}}}}, r"loguniform: low must be > 0"),
        ({"figure": {"metric": "force_rmse_z", "param": "env.qp.eps"}}, r"figure\.param: 'env\.qp\.eps' is not swept"),
        ({"figure": {"metric": "nope", "param": "policy.OS.Q"}}, r"figure\.metric: 'nope' is not a numeric metric"),
        ({"grid": {"env.scene.sponge.preset": ["sponge", "memory_foam"]}}, r"preset = 'memory_foam': .*soft_foam"),
        ({"seeds": 0}, r"suite: seeds: N = 0 "),
        ({"gird": {}}, r"unknown key 'gird'"),
    ],
)
def test_sweep_validation_names_the_bad_field(tmp_path: Path, change: dict, message: str) -> None:
    doc = fake_sweep(grid={"policy.OS.Q": [800.0]}, random=None, figure=None)
    doc.pop("random")
    doc.pop("figure")
    doc.update(change)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match=message) as info:
        load_sweep(path)
    assert str(path) in str(info.value)


def test_a_randomised_program_refuses_a_swept_disturbance_value() -> None:
    doc = yaml.safe_load(Path(REAL).read_text())
    doc["condition_kwargs"] = {"disturbed": {"params": {"randomize_disturbances": True}}}
    with pytest.raises(ConfigError, match=r"disturbance\.1_slow_lift\.amplitude: condition 'disturbed' randomises"):
        expand_sweep(SweepConfig.from_dict(doc))


def test_sweep_run_summary_is_grouped_by_the_swept_params_with_a_figure(tmp_path: Path) -> None:
    sweep = SweepConfig.from_dict(fake_sweep(seeds=[0, 1, 2]))
    run = run_sweep(sweep, tmp_path, progress=False)
    assert len(run.result.ran) == len(run.plan.episodes) and not run.result.failed
    episodes = read_episodes_csv(tmp_path / "episodes.csv")
    summary = pd.read_csv(tmp_path / "sweep_summary.csv")
    params = ["policy.OS.Q", "kwarg.lift", "policy.OS.k_max"]  # grid first, then random, as declared
    assert list(summary.columns[:5]) == ["base_policy", "base_condition", *params]
    assert len(summary) == 5 * 4 and (summary["ok"] == 3).all()
    # oracle: the plain mean/std over seeds of each (policy variant, condition variant) of episodes.csv
    for (p, c), g in episodes.groupby(["policy", "condition"]):
        row = summary[(summary["policy"] == p) & (summary["condition"] == c)]
        assert len(row) == 1
        assert row["force_rmse_z_mean"].iloc[0] == pytest.approx(g["force_rmse_z"].mean(), rel=1e-12)
        assert row["force_rmse_z_std"].iloc[0] == pytest.approx(g["force_rmse_z"].std(ddof=1), rel=1e-12)
        values = {**next(v.values for v in run.plan.policies if v.name == p)}
        values.update(next(v.values for v in run.plan.conditions if v.name == c))
        for key in params:
            expected = values.get(key)
            assert (pd.isna(row[key].iloc[0]) and expected is None) or row[key].iloc[0] == pytest.approx(expected)
    lifts = summary[summary["base_condition"] == "disturbed"].groupby("kwarg.lift")["peak_force_mean"].mean()
    assert lifts.loc[0.06] > lifts.loc[0.03]  # the swept lift reached the env: a bigger lift presses harder
    png = tmp_path / "figures" / "sweep_force_rmse_z_vs_policy.OS.Q.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (tmp_path / "sweep_summary.md").read_text()
    assert "| policy | condition | policy.OS.Q | kwarg.lift | policy.OS.k_max |" in md


def test_resume_refuses_a_changed_sweep_naming_the_change_unless_extended(tmp_path: Path) -> None:
    doc = fake_sweep(grid={"policy.OS.Q": [800.0]}, seeds=1, conditions=["disturbed"])
    doc.pop("random")
    doc.pop("figure")
    first = run_sweep(SweepConfig.from_dict(doc), tmp_path, progress=False)
    assert len(first.result.ran) == 2
    mtimes = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "episodes").glob("*.json")}

    again = run_sweep(SweepConfig.from_dict(doc), tmp_path, progress=False)  # same sweep: resumes, runs nothing
    assert not again.result.ran and len(again.result.skipped) == 2

    more_seeds = {**doc, "seeds": 3}
    with pytest.raises(
        ConfigError, match=r"holds a different sweep \(changed: seeds: \[0\] -> \[0, 1, 2\]\).*--extend"
    ):
        run_sweep(SweepConfig.from_dict(more_seeds), tmp_path, progress=False)
    changed = {**doc, "grid": {"policy.OS.Q": [900.0]}}
    with pytest.raises(ConfigError, match=r"changed: grid\.policy\.OS\.Q: \[800\.0\] -> \[900\.0\]"):
        run_sweep(SweepConfig.from_dict(changed), tmp_path, progress=False)
    with pytest.raises(ConfigError, match=r"--extend only adds episodes, but 1 episode\(s\)"):
        run_sweep(SweepConfig.from_dict(changed), tmp_path, progress=False, extend=True)

    grown = run_sweep(SweepConfig.from_dict(more_seeds), tmp_path, progress=False, extend=True)
    assert len(grown.result.ran) == 4 and len(grown.result.skipped) == 2
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "episodes").glob("*.json") if p.name in mtimes} == mtimes
    fresh = run_sweep(SweepConfig.from_dict(more_seeds), tmp_path / "fresh", progress=False)
    pd.testing.assert_frame_equal(
        read_episodes_csv(tmp_path / "episodes.csv").drop(columns=WALL_CLOCK),
        read_episodes_csv(tmp_path / "fresh" / "episodes.csv").drop(columns=WALL_CLOCK),
    )
    assert len(fresh.plan.episodes) == 6


def test_random_draws_follow_their_distributions() -> None:
    doc = fake_sweep(grid=None, figure=None)
    doc["random"] = {
        "seed": 3,
        "draws": 400,
        "params": {
            "policy.OS.Q": {"loguniform": [10.0, 1000.0]},
            "policy.OS.k_max": {"randint": [600, 602]},
            "kwarg.lift": {"choice": [0.03, 0.06]},
        },
    }
    plan = expand_sweep(SweepConfig.from_dict(doc))
    q = np.array([v.values["policy.OS.Q"] for v in plan.policies if v.base == "OS"])
    k = [v.values["policy.OS.k_max"] for v in plan.policies if v.base == "OS"]
    lifts = [v.values["kwarg.lift"] for v in plan.conditions]
    assert len(q) == 400 and q.min() >= 10.0 and q.max() <= 1000.0
    # log-uniform: log10 Q is uniform on [1, 3], mean 2, std 2/sqrt(12) = 0.577
    assert abs(np.log10(q).mean() - 2.0) < 4 * 0.577 / np.sqrt(400)
    assert set(k) == {600, 601, 602} and all(isinstance(x, int) for x in k)
    assert sorted(lifts) == [0.03, 0.03, 0.06, 0.06]  # equal draws are one variant: 2 per condition
    assert next(v.name for v in plan.conditions).startswith("nominal-")


def test_cli_runs_a_sweep_extends_it_and_reports_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from vicbench.cli import main

    doc = fake_sweep(grid={"policy.OS.Q": [800.0, 3200.0]}, seeds=1, conditions=["disturbed"])
    doc.pop("random")
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "run"
    base = ["run", "--sweep", str(path), "--out", str(out), "--no-progress"]
    assert main(base) == 0
    printed = capsys.readouterr()
    assert "| policy | condition | policy.OS.Q |" in printed.out and "3 episode(s) run" in printed.err
    assert main([*base, "--seeds", "2"]) == 2
    assert "seeds: [0] -> [0, 1]" in capsys.readouterr().err and len(list((out / "episodes").glob("*.json"))) == 3
    assert main([*base, "--seeds", "2", "--extend"]) == 0
    assert "3 episode(s) run, 3 resumed" in capsys.readouterr().err
    (out / "sweep_summary.md").unlink()
    assert main(["report", str(out), "--no-figures"]) == 0
    assert (out / "sweep_summary.md").is_file() and "| OS | disturbed | 800.0 |" in capsys.readouterr().out
    assert main([*base, "--policies", "LS"]) == 2
    assert "--policies cannot be combined with a sweep file" in capsys.readouterr().err

    suite = tmp_path / "suite.yaml"
    suite.write_text(yaml.safe_dump({**{k: doc[k] for k in ("name", "policies", "env_ids")}, "seeds": 1}))
    plain = ["run", "--suite", str(suite), "--out", str(tmp_path / "plain"), "--no-progress", "--no-figures"]
    assert main(plain) == 0
    assert main([*plain, "--seeds", "2"]) == 2
    assert "a folder never mixes configurations" in capsys.readouterr().err
    assert main([*plain, "--seeds", "2", "--extend"]) == 0
    assert "4 episode(s) run, 4 resumed" in capsys.readouterr().err
    assert main([*plain, "--seeds", "3", "--conditions", "disturbed", "--extend"]) == 2
    assert "--extend only adds episodes, but 4 episode(s)" in capsys.readouterr().err


@settings(max_examples=25, deadline=None)
@given(
    sizes=st.lists(st.integers(1, 3), min_size=1, max_size=3),
    q_values=st.lists(st.floats(0.0, 5000.0), min_size=1, max_size=3, unique=True),
    draws=st.integers(1, 3),
    seeds=st.integers(1, 2),
)
def test_expansion_is_the_cross_product_of_grids_and_draws(
    sizes: list[int], q_values: list[float], draws: int, seeds: int
) -> None:
    grid: dict = {f"kwarg.k{i}": [float(j) for j in range(n)] for i, n in enumerate(sizes)}
    grid["policy.OS.Q"] = q_values
    rand = {"seed": 1, "draws": draws, "params": {"policy.OS.k_max": {"uniform": [600.0, 1000.0]}}}
    plan = expand_sweep(SweepConfig.from_dict(fake_sweep(grid=grid, random=rand, figure=None, seeds=seeds)))
    n_env = int(np.prod(sizes))
    assert len(plan.conditions) == 2 * n_env  # nominal, disturbed x env grid
    assert len(plan.policies) == len(q_values) * draws + 1  # OS variants + LS
    assert len(plan.episodes) == len(plan.policies) * len(plan.conditions) * seeds
    assert len({e.key for e in plan.episodes}) == len(plan.episodes)
    assert len({e.task.key for e in plan.episodes}) == len(plan.episodes)
    points = {tuple(sorted(v.values.items())) for v in plan.conditions if v.base == "nominal"}
    expected = set(itertools.product(*(range(n) for n in sizes)))
    assert {tuple(int(x) for _, x in sorted(p)) for p in points} == expected
