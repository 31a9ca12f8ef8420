"""A run folder: its resume never reuses a stale episode, it holds one configuration, one run at a time, damaged
files are named and rerun, and its files get the usual mode.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from fakes.cleaning_env import fake_env_ids
from helpers import env_with_tests_on_path, err_line, fake_suite_file

from vicbench.benchmark import PolicySpec, SuiteConfig, read_episodes_csv
from vicbench.benchmark.episode_task import suite_tasks
from vicbench.cli import main
from vicbench.envs.reference import default_reference_path
from vicbench.io_atomic import to_jsonable
from vicbench.learning import load_model

TIMING = ["wall_s", "ticks_per_s"]


def test_editing_a_params_file_makes_the_resume_refuse_not_reuse_the_stale_episode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    params = tmp_path / "p.yaml"
    params.write_text(yaml.safe_dump({"qp": {"k_min": [200.0, 200.0, 200.0]}}))
    out = tmp_path / "run"
    argv = [
        "run", "--policies", "LS", "--conditions", "nominal", "--seeds", "1", "--out", str(out),
        "--env-kwarg", f"params={params}", "--env-kwarg", "max_episode_seconds=0.02", "--no-figures",
        "--no-progress",
    ]  # fmt: skip
    assert main(argv) == 0
    assert read_episodes_csv(out / "episodes.csv")["mean_k_z"].iloc[0] == pytest.approx(200.0)
    capsys.readouterr()
    params.write_text(yaml.safe_dump({"qp": {"k_min": [300.0, 300.0, 300.0]}}))
    assert main(argv) == 2
    line = err_line(capsys)
    assert "p.yaml" in line and "content changed" in line and "resumed" not in line
    assert read_episodes_csv(out / "episodes.csv")["mean_k_z"].iloc[0] == pytest.approx(200.0)  # not mixed


def test_episode_key_covers_reference_file_params_file_policy_params_and_version(tmp_path: Path) -> None:
    model = tmp_path / "model.npz"
    model.write_bytes(default_reference_path().read_bytes())
    suite = SuiteConfig(
        policies=(PolicySpec("OS", {"solver": "exact"}),), conditions=("nominal",), seeds=(0,),
        env_kwargs={"reference": str(model)},
    )  # fmt: skip
    before = suite_tasks(suite)[0].fingerprint()
    assert suite_tasks(suite)[0].fingerprint() == before  # deterministic
    model.write_bytes(model.read_bytes() + b"\0")  # same name, other content
    assert suite_tasks(suite)[0].fingerprint() != before
    other_params = suite.replace(policies=(PolicySpec("OS", {"solver": "qpsolvers"}),))
    assert suite_tasks(other_params)[0].fingerprint() != suite_tasks(suite)[0].fingerprint()
    import vicbench.benchmark.episode_task as task_module

    task = suite_tasks(suite)[0]
    fp = task.fingerprint()
    old = task_module.__version__
    try:
        task_module.__version__ = old + ".post1"
        assert suite_tasks(suite)[0].fingerprint() != fp
    finally:
        task_module.__version__ = old


def test_a_different_config_on_the_same_out_is_refused_naming_what_differs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    suite = fake_suite_file(tmp_path)
    out = tmp_path / "run"
    assert main(["run", "--suite", str(suite), "--out", str(out), "--no-progress"]) == 0
    table = (out / "episodes.csv").read_text()
    capsys.readouterr()
    assert main(["run", "--suite", str(suite), "--out", str(out), "--no-progress",
                 "--env-kwarg", "max_episode_seconds=0.2"]) == 2  # fmt: skip
    line = err_line(capsys)
    assert "different configuration" in line and "env_kwargs" in line and "0.2" in line
    assert (out / "episodes.csv").read_text() == table
    # what does not change results may change: more workers resume everything
    assert main(["run", "--suite", str(suite), "--out", str(out), "--no-progress", "--workers", "2"]) == 0
    assert "0 episode(s) run, 4 resumed" in capsys.readouterr().err


def test_a_folder_that_is_not_a_run_folder_is_never_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    user = tmp_path / "mine"
    user.mkdir()
    (user / "config.json").write_text('{"my": "settings"}')
    (user / "summary.csv").write_text("a,b\n1,2\n")
    monkeypatch.chdir(user)
    assert main(["run", "--suite", str(fake_suite_file(tmp_path)), "--out", ".", "--no-progress"]) == 2
    assert "not a vicbench run folder" in err_line(capsys)
    assert sorted(p.name for p in user.iterdir()) == ["config.json", "summary.csv"]
    assert (user / "config.json").read_text() == '{"my": "settings"}'


def test_two_runs_on_one_folder_at_once_the_second_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    policy = tmp_path / "slow.py"
    policy.write_text(
        "import time\nimport numpy as np\n\n"
        "class Slow:\n"
        "    def __init__(self, env):\n        pass\n\n"
        "    def reset(self, seed=None):\n        pass\n\n"
        "    def act(self, obs):\n        time.sleep(0.05)\n        return np.full(3, 500.0)\n"
    )
    suite = fake_suite_file(tmp_path, policies=[f"{policy}:Slow"], seeds=1)
    out = tmp_path / "run"
    env = env_with_tests_on_path()  # the fake env importable in the workers
    first = subprocess.Popen(
        [sys.executable, "-m", "vicbench.cli", "run", "--suite", str(suite), "--out", str(out), "--no-progress"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not (out / "config.json").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert first.poll() is None, "the first run ended before the second could start"
        assert main(["run", "--suite", str(suite), "--out", str(out), "--no-progress"]) == 2
        assert "in use by another vicbench run" in err_line(capsys)
    finally:
        rc = first.wait(timeout=120)
    assert rc == 0, first.stderr.read().decode() if first.stderr else ""
    assert len(read_episodes_csv(out / "episodes.csv")) == 1


def test_a_truncated_episode_record_is_reported_by_name_and_rerun(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    suite = fake_suite_file(tmp_path)
    out, fresh = tmp_path / "run", tmp_path / "fresh"
    assert main(["run", "--suite", str(suite), "--out", str(out), "--no-progress"]) == 0
    npz = out / "episodes" / "HS__nominal__1.npz"
    npz.write_bytes(npz.read_bytes()[: npz.stat().st_size // 2])
    capsys.readouterr()
    assert main(["report", str(out)]) == 0
    captured = capsys.readouterr()
    assert "HS__nominal__1.npz" in captured.err and "damaged" in captured.err
    assert "HS__nominal__1" in captured.out  # listed as missing in the summary
    assert main(["run", "--suite", str(suite), "--out", str(out), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "HS__nominal__1.npz" in err and "1 episode(s) run, 3 resumed" in err
    assert main(["run", "--suite", str(suite), "--out", str(fresh), "--no-progress"]) == 0
    a = read_episodes_csv(out / "episodes.csv").drop(columns=TIMING)
    b = read_episodes_csv(fresh / "episodes.csv").drop(columns=TIMING)
    pd.testing.assert_frame_equal(a, b)


def test_a_suite_with_tuples_in_its_kwargs_resumes_in_its_own_folder(tmp_path: Path) -> None:
    """config.json stores lists; the same suite (tuples in its condition kwargs) is not 'a different config'."""
    from vicbench.benchmark.run_folder import config_differences
    from vicbench.benchmark.suite import load_suite

    suite = dataclasses.replace(
        load_suite("smoke"),
        condition_kwargs={"disturbed": {"disturbances": [{"type": "human_stop", "duration_range": (1.0, 2.0)}]}},
    )
    stored = json.loads(json.dumps({"suite": to_jsonable(suite.to_dict())}))
    assert config_differences(stored, suite, {}) == []


def test_run_folder_files_have_the_same_mode_as_learning_files(tmp_path: Path) -> None:

    from vicbench.benchmark import PolicySpec, run_suite
    from vicbench.learning import save_model

    old = os.umask(0o022)
    try:
        suite = SuiteConfig(policies=(PolicySpec("LS"),), conditions=("nominal",), seeds=(0,),
                            env_ids=fake_env_ids(), figures=False)  # fmt: skip
        run_suite(suite, tmp_path / "run", progress=False)
        save_model(load_model(default_reference_path()), tmp_path / "model.npz")
    finally:
        os.umask(old)
    learned = (tmp_path / "model.npz").stat().st_mode & 0o777
    assert learned == 0o644
    written = [p for p in (tmp_path / "run").rglob("*") if p.is_file() and p.name != ".vicbench.lock"]
    assert written and {p.stat().st_mode & 0o777 for p in written} == {learned}
