"""The ``vicbench`` command line, end to end on the fake env."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import pytest
import yaml
from fakes.cleaning_env import fake_env_ids
from helpers import err_line, make_demo

import vicbench
import vicbench.learning
import vicbench.teaching
from vicbench.benchmark import read_episodes_csv, read_summary_csv
from vicbench.cli import main
from vicbench.envs.params import resolve_params
from vicbench.errors import ConfigError
from vicbench.learning.demonstration import save_demo

FINITE = [
    "force_rmse_z",
    "force_mae_z",
    "pos_rmse",
    "peak_force",
    "completed_fraction",
    "wiped_fraction",
    "stick_slip_x",
    "tank_min",
    "tank_final",
    "mean_k_z",
    "energy_exchanged",
    "wall_s",
    "ticks_per_s",
]


def _suite_file(tmp_path: Path, **extra) -> Path:
    doc = {
        "name": "cli-test",
        "policies": ["HS", {"name": "OS", "params": {"solver": "exact"}}],
        "conditions": ["nominal", "disturbed"],
        "seeds": 1,
        "env_ids": fake_env_ids(),
        "env_kwargs": {"max_episode_seconds": 0.9},
        **extra,
    }
    path = tmp_path / "suite.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_run_end_to_end_writes_tables_and_figures_and_prints_the_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code = main(["run", "--suite", str(_suite_file(tmp_path)), "--out", str(out), "--no-progress"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "| policy | condition | ok/n |" in captured.out and "| OS | disturbed | 1/1 |" in captured.out
    for name in (
        "episodes.csv",
        "summary.csv",
        "summary.md",
        "config.json",
        "figures/summary.png",
        "figures/OS__nominal.png",
        "figures/HS__disturbed.png",
    ):
        assert (out / name).is_file(), name
    df = read_episodes_csv(out / "episodes.csv")
    assert len(df) == 4 and (df["status"] == "ok").all()
    for col in FINITE:
        # A safety stop before the first full sliding window leaves stick_slip_x undefined (NaN).
        rows = df[~df["safety_stop"].astype(bool)] if col == "stick_slip_x" else df
        assert rows[col].map(math.isfinite).all(), col
    summary = read_summary_csv(out / "summary.csv")
    assert len(summary) == 4 and summary["force_rmse_z_mean"].map(math.isfinite).all()

    # Re-render without rerunning: same tables, figures back.
    before = (out / "summary.csv").read_text()
    (out / "figures" / "OS__nominal.png").unlink()
    (out / "summary.md").unlink()
    assert main(["report", str(out)]) == 0
    assert (out / "summary.csv").read_text() == before
    assert (out / "figures" / "OS__nominal.png").is_file() and (out / "summary.md").is_file()
    assert "| HS | nominal | 1/1 |" in capsys.readouterr().out


def test_run_overrides_policies_conditions_seeds_and_env_kwargs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    args = [
        "run",
        "--suite",
        str(_suite_file(tmp_path)),
        "--out",
        str(out),
        "--no-progress",
        "--no-figures",
        "--policies",
        "OS,test_policies:ScaledPolicy",
        "--conditions",
        "nominal",
        "--seeds",
        "0,3",
        "--env-kwarg",
        "max_episode_seconds=0.3",
        "--workers",
        "1",
    ]
    assert main(args) == 0
    df = read_episodes_csv(out / "episodes.csv")
    assert sorted(set(df["policy"])) == ["OS", "ScaledPolicy"]
    assert sorted(set(df["seed"])) == [0, 3] and set(df["condition"]) == {"nominal"}
    assert (df["steps"] == 300).all()
    assert not (out / "figures").exists()
    assert "2 failed" not in capsys.readouterr().err


def test_failed_episodes_give_exit_code_1_and_are_listed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    args = [
        "run",
        "--suite",
        str(_suite_file(tmp_path)),
        "--out",
        str(out),
        "--no-progress",
        "--no-figures",
        "--policies",
        "LS,test_benchmark_runner:NaNPolicy",
        "--conditions",
        "nominal",
    ]
    assert main(args) == 1
    captured = capsys.readouterr()
    assert "## Failed episodes" in captured.out and "1 failed" in captured.err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--suite", "nosuch"], "no built-in suite 'nosuch'"),
        (["run", "--policies", "XS", "--out", "{tmp}/r"], "unknown policy 'XS'"),
        (["report", "{tmp}/empty"], "run directory not found"),
        (["learn", "{tmp}/no_demos", "--out", "{tmp}/m.npz"], "demonstration directory not found"),
        (
            ["learn", "{tmp}", "--out", "{tmp}/m.npz", "--config", "{tmp}/fit.yaml"],
            "GMMFitConfig: unknown key 'wrong_key'",
        ),
    ],
)
def test_errors_print_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    (tmp_path / "fit.yaml").write_text("n_components: 3\nwrong_key: 1\n")
    code = main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert code == 2
    assert message in err_line(capsys, alone=True)


def test_suite_with_unknown_key_is_rejected_naming_the_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--suite", str(_suite_file(tmp_path, seed=3)), "--out", str(tmp_path / "r")]) == 2
    assert "unknown key 'seed'" in err_line(capsys, alone=True)


def test_teach_parses_its_arguments_and_calls_the_teaching_session(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    got: list[tuple] = []

    def fake_teach(out, n_demos, seed, *, progress, overwrite, workers):
        got.append((out, n_demos, seed, overwrite, workers))
        progress(0, n_demos, 5, 10)
        return [Path(out) / "demo_000.npz"]

    monkeypatch.setattr(vicbench.teaching, "teach", fake_teach)
    assert main(["teach", "--out", str(tmp_path), "--demos", "2", "--seed", "4", "--overwrite"]) == 0
    assert got == [(tmp_path, 2, 4, True, max(1, min(len(os.sched_getaffinity(0)), 2)))]
    assert main(["teach", "--out", str(tmp_path), "--demos", "3", "--workers", "1"]) == 0
    assert got[-1] == (tmp_path, 3, 0, False, 1)
    assert str(tmp_path / "demo_000.npz") in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["teach", "--help"])
    assert exc.value.code == 0 and "--out DEMOS_DIR" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["teach", "--demos", "3"])  # --out is required
    assert exc.value.code == 2

    def bad_teach(*args, **kwargs):
        raise ConfigError("n_demos: bad")

    monkeypatch.setattr(vicbench.teaching, "teach", bad_teach)
    capsys.readouterr()
    assert main(["teach", "--out", str(tmp_path), "--demos", "0"]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == "vicbench: error: n_demos: bad"


def test_learn_calls_the_learning_package_with_the_fit_config(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    calls = []

    class _Report:
        chosen_k, n_samples, fit_time_s = 7, 1234, 0.5

    class _Result:
        report = _Report()

    def fake_learn(demos_dir, out_path, config):
        calls.append((Path(demos_dir), Path(out_path), config))
        return _Result()

    monkeypatch.setattr(vicbench.learning, "learn_from_directory", fake_learn)
    (tmp_path / "fit.yaml").write_text("k_min: 2\nk_max: 9\n")
    args = [
        "learn",
        str(tmp_path),
        "--out",
        str(tmp_path / "m.npz"),
        "--config",
        str(tmp_path / "fit.yaml"),
        "--n-components",
        "7",
    ]
    assert main(args) == 0
    ((demos, model, config),) = calls
    assert demos == tmp_path and model == tmp_path / "m.npz"
    assert (config.k_min, config.k_max, config.n_components) == (2, 9, 7)
    assert "fitted K = 7" in capsys.readouterr().out


def test_list_shows_policies_suites_and_metrics(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "LS, HS, OS" in out and "default" in out and "force_rmse_z [N]" in out


def test_out_naming_an_existing_file_is_an_error_for_run_teach_and_learn(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a_file = tmp_path / "taken"
    a_file.write_text("mine")
    assert main(["run", "--out", str(a_file), "--no-progress"]) == 2
    assert "is an existing file" in err_line(capsys, alone=True)
    assert main(["teach", "--out", str(a_file)]) == 2
    assert "is an existing file" in err_line(capsys, alone=True)
    assert main(["run", "--out", str(a_file / "sub"), "--no-progress"]) == 2
    assert "is a file, not a folder" in err_line(capsys, alone=True)
    assert main(["teach", "--out", str(a_file / "sub")]) == 2
    assert "is a file" in err_line(capsys, alone=True)
    demos = tmp_path / "demos"
    demos.mkdir()
    assert main(["learn", str(demos), "--out", str(tmp_path)]) == 2
    assert "--out" in err_line(capsys, alone=True)
    assert main(["learn", str(a_file), "--out", str(tmp_path / "m.npz")]) == 2
    assert "demonstration directory not found" in err_line(capsys, alone=True)
    assert a_file.read_text() == "mine"


def test_non_utf8_yaml_is_an_error_naming_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("name: caf\xe9\n".encode("latin-1"))
    assert main(["run", "--suite", str(bad), "--out", str(tmp_path / "r")]) == 2
    assert "latin1.yaml" in err_line(capsys, alone=True)
    with pytest.raises(ConfigError, match=r"latin1\.yaml: not UTF-8"):
        resolve_params(bad)
    demos = tmp_path / "demos"
    demos.mkdir()
    assert main(["learn", str(demos), "--out", str(tmp_path / "m.npz"), "--config", str(bad)]) == 2
    assert "latin1.yaml" in err_line(capsys, alone=True)


@pytest.mark.parametrize("seeds", ["100000000000000000000000", "1000000000", "0,99999999999999999999999"])
def test_absurd_seed_counts_are_errors_before_anything_is_built(
    seeds: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", "--seeds", seeds, "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    assert "seeds" in err_line(capsys, alone=True)
    assert not (tmp_path / "r").exists()


def test_teach_checks_out_before_simulating(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def must_not_run(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("teach simulated before checking --out")

    monkeypatch.setattr(vicbench.teaching, "teach", must_not_run)
    demos = tmp_path / "demos"
    save_demo(make_demo(), demos / "demo_000.npz")
    assert main(["teach", "--out", str(demos)]) == 2
    assert "already holds 1 demonstration" in err_line(capsys, alone=True)
