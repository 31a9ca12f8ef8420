"""Issue 10, items 1-3 and 7: stale resume, names read back from disk, guarded --out, damaged episode files.

Each test drives the real CLI (``vicbench.cli.main``) or ``run_suite``; item 1 runs the real
table-cleaning environment with a params YAML file, the others the fast fake environment.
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
from test_benchmark_fake_env import fake_env_ids

from vicbench.benchmark import PolicySpec, SuiteConfig, read_episodes_csv
from vicbench.benchmark.episode_task import suite_tasks
from vicbench.cli import main
from vicbench.envs.reference import default_reference_path
from vicbench.io_atomic import to_jsonable

TESTS = Path(__file__).parent
TIMING = ["wall_s", "ticks_per_s"]


def _err_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if ln.startswith("vicbench: error: ")]
    assert len(err) == 1, err
    return err[0]


def _fake_suite_file(tmp_path: Path, **extra) -> Path:
    doc = {
        "name": "reliability",
        "policies": ["LS", "HS"],
        "conditions": ["nominal"],
        "seeds": 2,
        "env_ids": fake_env_ids(),
        "env_kwargs": {"max_episode_seconds": 0.3},
        "figures": False,
        **extra,
    }
    path = tmp_path / "suite.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _files_outside(root: Path, inside: Path) -> set[Path]:
    return {p for p in root.rglob("*") if inside not in p.parents and p != inside}


# -- item 1 -------------------------------------------------------------------------------------------


def test_item1_editing_a_params_file_makes_the_resume_refuse_not_reuse_the_stale_episode(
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
    line = _err_line(capsys)
    assert "p.yaml" in line and "content changed" in line and "resumed" not in line
    assert read_episodes_csv(out / "episodes.csv")["mean_k_z"].iloc[0] == pytest.approx(200.0)  # not mixed


def test_item1_episode_key_covers_reference_file_params_file_policy_params_and_version(tmp_path: Path) -> None:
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


# -- item 2 -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("where", ["relative", "absolute"])
def test_item2_a_crafted_run_folder_cannot_make_report_write_outside_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], where: str
) -> None:
    out = tmp_path / "nested" / "run"
    assert main(["run", "--suite", str(_fake_suite_file(tmp_path, figures=True)), "--out", str(out),
                 "--no-progress"]) == 0  # fmt: skip
    crafted = "../../../escaped" if where == "relative" else str(tmp_path / "escaped")
    path = out / "episodes" / "LS__nominal__0.json"
    doc = json.loads(path.read_text())
    doc["row"]["policy"] = crafted
    doc["task"]["policy"]["label"] = crafted.replace("/", "_").replace(".", "x")  # a valid label is not enough
    doc["task"]["condition"] = "../up"
    path.write_text(json.dumps(doc))
    (out / "config.json").unlink()  # no suite: every stored episode is read back
    before = _files_outside(tmp_path, out)
    capsys.readouterr()
    assert main(["report", str(out)]) == 0
    assert _files_outside(tmp_path, out) == before, "report wrote outside the run folder"
    err = capsys.readouterr().err
    assert "LS__nominal__0.json" in err and "warning" in err
    assert not list(tmp_path.rglob("escaped*")) and not (out / "up").exists()


# -- item 3 -------------------------------------------------------------------------------------------


def test_item3_a_different_config_on_the_same_out_is_refused_naming_what_differs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    suite = _fake_suite_file(tmp_path)
    out = tmp_path / "run"
    assert main(["run", "--suite", str(suite), "--out", str(out), "--no-progress"]) == 0
    table = (out / "episodes.csv").read_text()
    capsys.readouterr()
    assert main(["run", "--suite", str(suite), "--out", str(out), "--no-progress",
                 "--env-kwarg", "max_episode_seconds=0.2"]) == 2  # fmt: skip
    line = _err_line(capsys)
    assert "different configuration" in line and "env_kwargs" in line and "0.2" in line
    assert (out / "episodes.csv").read_text() == table
    # what does not change results may change: more workers resume everything
    assert main(["run", "--suite", str(suite), "--out", str(out), "--no-progress", "--workers", "2"]) == 0
    assert "0 episode(s) run, 4 resumed" in capsys.readouterr().err


def test_item3_a_folder_that_is_not_a_run_folder_is_never_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    user = tmp_path / "mine"
    user.mkdir()
    (user / "config.json").write_text('{"my": "settings"}')
    (user / "summary.csv").write_text("a,b\n1,2\n")
    monkeypatch.chdir(user)
    assert main(["run", "--suite", str(_fake_suite_file(tmp_path)), "--out", ".", "--no-progress"]) == 2
    assert "not a vicbench run folder" in _err_line(capsys)
    assert sorted(p.name for p in user.iterdir()) == ["config.json", "summary.csv"]
    assert (user / "config.json").read_text() == '{"my": "settings"}'


def test_item3_two_runs_on_one_folder_at_once_the_second_is_refused(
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
    suite = _fake_suite_file(tmp_path, policies=[f"{policy}:Slow"], seeds=1)
    out = tmp_path / "run"
    # the tests' own modules (the fake env) on the workers' path, then the caller's PYTHONPATH
    paths = [str(TESTS), *(p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(paths)}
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
        assert "in use by another vicbench run" in _err_line(capsys)
    finally:
        rc = first.wait(timeout=120)
    assert rc == 0, first.stderr.read().decode() if first.stderr else ""
    assert len(read_episodes_csv(out / "episodes.csv")) == 1


# -- item 7 -------------------------------------------------------------------------------------------


def test_item7_a_truncated_episode_record_is_reported_by_name_and_rerun(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    suite = _fake_suite_file(tmp_path)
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
