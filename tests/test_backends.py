"""Execution backends: identical tables on local 1 / local 2 / Ray, Ray worker death, the CLI flags.

One local Ray (2 CPUs, no dashboard) is started for the module, through the
backend's own start-up path, and shut down at the end.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import ray
from fakes.cleaning_env import fake_env_ids

from vicbench.benchmark import PolicySpec, SuiteConfig, read_episodes_csv, run_suite
from vicbench.benchmark.backends import LocalBackend, RayBackend, make_backend
from vicbench.cli import main
from vicbench.episode_record import EpisodeRecord
from vicbench.errors import ConfigError
from vicbench.policies import ConstantStiffness

WALL_CLOCK = ["wall_s", "ticks_per_s"]
MODULE = "test_backends"


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray with 2 CPUs for the whole module (started as ``--backend ray`` starts it)."""
    assert not ray.is_initialized()
    started = RayBackend(workers=2)._connect(ray)
    assert started and ray.cluster_resources().get("CPU") == 2
    try:
        yield ray
    finally:
        ray.shutdown()


def _suite(**changes) -> SuiteConfig:
    base = SuiteConfig(
        name="fake",
        policies=(PolicySpec("LS"), PolicySpec("OS")),
        seeds=(0, 1),
        env_ids=fake_env_ids(),
        figures=False,
    )
    return base.replace(**changes)


def _table(run_dir: Path) -> pd.DataFrame:
    return read_episodes_csv(run_dir / "episodes.csv").drop(columns=WALL_CLOCK)


class DieOncePolicy(ConstantStiffness):
    """Kills its worker process the first time it is built for a given ``marker`` file, then holds ``k``."""

    def __init__(self, env, k: float, marker: str) -> None:
        if not os.path.exists(marker):
            Path(marker).write_text(str(os.getpid()))
            os._exit(17)
        super().__init__(env, k)


class AlwaysDiePolicy(ConstantStiffness):
    """Kills its worker process every time."""

    def __init__(self, env, k: float) -> None:
        os._exit(17)


def test_backend_ray_starts_a_local_ray_on_demand_and_stops_it(tmp_path: Path) -> None:
    assert not ray.is_initialized()  # runs before the module's Ray is started
    suite = _suite(policies=(PolicySpec("LS"),), conditions=("nominal",), seeds=(0, 1))
    result = run_suite(suite, tmp_path, backend=make_backend("ray", workers=2), progress=False)
    assert len(result.ran) == 2 and not result.failed
    assert not ray.is_initialized()  # it shut down the Ray it started


def test_episode_tables_are_identical_on_local_1_local_2_and_ray(tmp_path: Path, local_ray) -> None:
    suite = _suite()
    runs = {
        "local1": LocalBackend(workers=1),
        "local2": LocalBackend(workers=2),
        "ray": RayBackend(workers=2),
    }
    for name, backend in runs.items():
        result = run_suite(suite, tmp_path / name, backend=backend, progress=False)
        assert len(result.ran) == 8 and not result.failed, name
    assert ray.is_initialized()  # the backend used the module's Ray and did not shut it down
    ref = _table(tmp_path / "local1")
    assert ref["force_rmse_z"].nunique() > 1  # seeds and policies differ: the comparison is not vacuous
    for name in ("local2", "ray"):
        pd.testing.assert_frame_equal(_table(tmp_path / name), ref, check_exact=True)
        for key in ("OS__disturbed__1", "LS__nominal__0"):
            a = EpisodeRecord.load(tmp_path / "local1" / "episodes" / f"{key}.npz")
            b = EpisodeRecord.load(tmp_path / name / "episodes" / f"{key}.npz")
            np.testing.assert_array_equal(a.force_true, b.force_true)
            np.testing.assert_array_equal(a.stiffness, b.stiffness)


def test_a_dead_ray_worker_loses_only_its_episode_and_it_is_retried_once(tmp_path: Path, local_ray) -> None:
    marker = tmp_path / "died_once"
    suite = _suite(
        policies=(
            PolicySpec("constant", {"k": 500.0}, label="steady"),
            PolicySpec(f"{MODULE}:DieOncePolicy", {"k": 500.0, "marker": str(marker)}, label="dies-once"),
            PolicySpec(f"{MODULE}:AlwaysDiePolicy", {"k": 500.0}, label="always-dies"),
        ),
        conditions=("nominal",),
        seeds=(0,),
    )
    result = run_suite(suite, tmp_path / "run", backend=RayBackend(workers=2), progress=False)
    assert marker.is_file()  # the first attempt of dies-once did kill its worker
    table = read_episodes_csv(tmp_path / "run" / "episodes.csv").set_index("policy")
    assert table.loc["dies-once", "status"] == "ok"  # retried once, on a fresh worker
    assert table.loc["steady", "status"] == "ok"
    assert table.loc["always-dies", "status"] == "env_error"
    assert "worker process running this episode died (Ray: WorkerCrashedError)" in table.loc["always-dies", "error"]
    assert result.failed == ["always-dies__nominal__0"]
    metrics = ["force_rmse_z", "pos_rmse", "mean_k_x", "steps"]
    pd.testing.assert_series_equal(
        table.loc["dies-once", metrics], table.loc["steady", metrics], check_names=False
    )  # the retried episode is the same episode as an undisturbed one with the same stiffness


def test_ray_results_stream_back_and_an_interrupted_ray_sweep_resumes(tmp_path: Path, local_ray) -> None:
    suite = _suite(seeds=(0, 1, 2))
    seen: list[str] = []

    def stop_after_two(row) -> None:
        seen.append(f"{row['policy']}__{row['condition']}__{row['seed']}")
        assert (tmp_path / "run" / "episodes" / f"{seen[-1]}.json").is_file()  # saved before it is reported
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_suite(suite, tmp_path / "run", backend=RayBackend(), progress=False, on_episode=stop_after_two)
    assert len(seen) == 2  # rows arrive one by one as episodes finish, not at the end
    assert {p.stem for p in (tmp_path / "run" / "episodes").glob("*.json")} == set(seen)
    resumed = run_suite(suite, tmp_path / "run", backend=RayBackend(), progress=False)
    assert sorted(resumed.skipped) == sorted(seen) and len(resumed.ran) == 12 - 2
    run_suite(suite, tmp_path / "fresh", backend=LocalBackend(1), progress=False)
    pd.testing.assert_frame_equal(_table(tmp_path / "run"), _table(tmp_path / "fresh"), check_exact=True)


def _module_files() -> dict[str, str]:
    import vicbench.benchmark
    import vicbench.envs.table_cleaning
    import vicbench.robot

    return {m.__name__: m.__file__ for m in (vicbench.envs.table_cleaning, vicbench.robot, vicbench.benchmark)}


def test_ray_workers_run_the_drivers_code_and_real_env_episodes_match(tmp_path: Path, local_ray) -> None:
    assert ray.get(ray.remote(_module_files).remote()) == _module_files()  # no other installation shadows ours
    suite = SuiteConfig(
        name="real",
        policies=(PolicySpec("HS"), PolicySpec("OS")),
        conditions=("disturbed",),
        seeds=(0,),
        env_kwargs={"max_episode_seconds": 0.4, "decision_every": 10},
        figures=False,
    )
    run_suite(suite, tmp_path / "local", backend=LocalBackend(1), progress=False)
    run_suite(suite, tmp_path / "ray", backend=RayBackend(), progress=False)
    table = _table(tmp_path / "local")
    assert (table["status"] == "ok").all() and table["steps"].tolist() == [400, 400]
    pd.testing.assert_frame_equal(_table(tmp_path / "ray"), table, check_exact=True)


def test_cli_backend_ray_gives_the_table_of_backend_local(tmp_path: Path, local_ray, capsys) -> None:
    suite = tmp_path / "suite.yaml"
    ids = fake_env_ids()
    suite.write_text(
        "name: cli\npolicies: [HS, OS]\nconditions: [disturbed]\nseeds: [3, 4]\nfigures: false\n"
        f"env_ids: {{disturbed: '{ids['disturbed']}'}}\n"
    )
    common = ["run", "--suite", str(suite), "--no-progress", "--workers", "2"]
    assert main([*common, "--backend", "local", "--out", str(tmp_path / "local")]) == 0
    assert main([*common, "--backend", "ray", "--out", str(tmp_path / "ray")]) == 0
    pd.testing.assert_frame_equal(_table(tmp_path / "ray"), _table(tmp_path / "local"), check_exact=True)


def test_backend_choices_are_validated_with_clear_errors(capsys) -> None:
    with pytest.raises(ConfigError, match="backend: 'dask' is not one of local, ray"):
        make_backend("dask")
    with pytest.raises(ConfigError, match="address: only the ray backend"):
        make_backend("local", address="auto")
    with pytest.raises(ConfigError, match="workers: expected an integer >= 1, got 0"):
        make_backend("ray", workers=0)
    assert main(["run", "--backend", "local", "--address", "auto", "--seeds", "1"]) == 2
    assert "address: only the ray backend" in capsys.readouterr().err
