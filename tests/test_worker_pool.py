"""Faults under ``vicbench run --workers 2``: a plug-in that kills its worker process or calls sys.exit, and a
SIGKILL or SIGTERM of the parent (no orphaned worker, resumable).

Every test runs ``vicbench run`` in a subprocess (the fault kills processes) on the fast fake
environment; the plug-in policies are files written by the test.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml
from fakes.cleaning_env import fake_env_ids
from helpers import env_with_tests_on_path

from vicbench.benchmark import read_episodes_csv

PLUGINS = '''
import os
import sys
import time

import numpy as np


class _Base:
    def __init__(self, env):
        self.seed = None

    def reset(self, seed=None):
        self.seed = seed

    def act(self, obs):
        return np.full(3, 500.0)


class HardExit(_Base):
    """Kills its process on seed 0 (every time), behaves on the others."""

    def act(self, obs):
        if self.seed == 0:
            os._exit(7)
        return super().act(obs)


class SoftExit(_Base):
    def act(self, obs):
        sys.exit(3)


class Sleepy(_Base):
    def act(self, obs):
        time.sleep(0.2)
        return super().act(obs)
'''


def _setup(tmp_path: Path, policies: list[str], seeds: int = 2) -> tuple[Path, dict[str, str]]:
    (tmp_path / "plugins.py").write_text(PLUGINS)
    doc = {
        "name": "faults",
        "policies": policies,
        "conditions": ["nominal"],
        "seeds": seeds,
        "env_ids": fake_env_ids(),
        "env_kwargs": {"max_episode_seconds": 0.3},
        "figures": False,
    }
    suite = tmp_path / "suite.yaml"
    suite.write_text(yaml.safe_dump(doc))
    env = env_with_tests_on_path()  # the fake env importable in the workers
    return suite, env


def _run(args: list[str], env: dict[str, str], cwd: Path, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "vicbench.cli", "run", "--no-progress", *args]
    return subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def _children(pid: int) -> set[int]:
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rpartition(")")[2].split()[1]) == pid:
                out.add(int(entry.name))
    return out


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for pid in pids:
        try:
            state = (Path("/proc") / str(pid) / "stat").read_text().rpartition(")")[2].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.add(pid)
    return alive


def test_a_plugin_that_kills_its_worker_costs_only_its_own_episode(tmp_path: Path) -> None:
    suite, env = _setup(tmp_path, ["LS", "plugins.py:HardExit", "plugins.py:SoftExit"])
    out = tmp_path / "run"
    done = _run(["--suite", str(suite), "--out", str(out), "--workers", "2"], env, tmp_path)
    assert done.returncode == 1, done.stderr  # some episodes failed, the sweep finished
    assert "Traceback" not in done.stderr
    table = read_episodes_csv(out / "episodes.csv").set_index(["policy", "seed"])
    assert len(table) == 6
    crashed = table.loc[("HardExit", 0)]
    assert crashed["status"] == "env_error"
    assert "died" in crashed["error"] and "exit code 7" in crashed["error"] and "2 times" in crashed["error"]
    assert table.loc[("HardExit", 1)]["status"] == "ok"  # the innocent episode of the same plug-in
    for seed in (0, 1):
        assert table.loc[("LS", seed)]["status"] == "ok"
        row = table.loc[("SoftExit", seed)]
        assert row["status"] == "policy_error" and "sys.exit(3)" in row["error"]
    again = _run(["--suite", str(suite), "--out", str(out), "--workers", "2"], env, tmp_path)
    assert again.returncode == 1 and "0 episode(s) run, 6 resumed" in again.stderr, again.stderr


def test_sys_exit_in_act_in_process_gives_a_row_not_a_silent_end(tmp_path: Path) -> None:
    suite, env = _setup(tmp_path, ["plugins.py:SoftExit", "LS"], seeds=1)
    out = tmp_path / "run"
    done = _run(["--suite", str(suite), "--out", str(out), "--workers", "1"], env, tmp_path)
    assert done.returncode == 1, done.stderr
    table = read_episodes_csv(out / "episodes.csv")
    assert list(table["status"]) == ["policy_error", "ok"]


def _start_sleepy(tmp_path: Path) -> tuple[subprocess.Popen[bytes], set[int], Path, dict[str, str], Path]:
    suite, env = _setup(tmp_path, ["plugins.py:Sleepy"], seeds=4)
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "vicbench.cli", "run", "--no-progress", "--suite", str(suite), "--out", str(out),
           "--workers", "2"]  # fmt: skip
    parent = subprocess.Popen(cmd, env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    workers: set[int] = set()
    while time.monotonic() < deadline:
        workers = _children(parent.pid)
        if len(workers) >= 2 and list(out.glob("episodes/*.json")) == [] and (out / "config.json").exists():
            time.sleep(1.0)  # the workers are inside their first episode
            break
        time.sleep(0.1)
    assert len(workers) >= 2, "the workers did not start"
    return parent, workers, out, env, suite


def _wait_gone(pids: set[int], seconds: float) -> set[int]:
    deadline = time.monotonic() + seconds
    while _alive(pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return _alive(pids)


def test_sigkill_of_the_parent_leaves_no_orphaned_worker(tmp_path: Path) -> None:
    parent, workers, _out, _env, _suite = _start_sleepy(tmp_path)
    try:
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=30)
        left = _wait_gone(workers, 10.0)
        assert not left, f"workers {sorted(left)} outlived their parent by 10 s"
    finally:
        for pid in _alive(workers):
            os.kill(pid, signal.SIGKILL)


def test_sigterm_stops_the_run_like_ctrl_c_and_it_resumes(tmp_path: Path) -> None:
    parent, workers, out, env, suite = _start_sleepy(tmp_path)
    try:
        parent.send_signal(signal.SIGTERM)
        assert parent.wait(timeout=30) == 130
        left = _wait_gone(workers, 10.0)
        assert not left, f"workers {sorted(left)} outlived the SIGTERM-ed run"
    finally:
        for pid in _alive(workers):
            os.kill(pid, signal.SIGKILL)
    done = _run(["--suite", str(suite), "--out", str(out), "--workers", "2"], env, tmp_path)
    assert done.returncode == 0, done.stderr
    assert len(read_episodes_csv(out / "episodes.csv")) == 4
