"""`vicbench train`: end to end, resume after a kill, config mismatch refused, saved model reproduces its actions."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import vicbench
from vicbench.cli import main
from vicbench.config_loading import from_mapping
from vicbench.policies import make_policy
from vicbench.rl import OBS_SCALES, TrainConfig, make_rl_env, rl_observation_vector, shipped_model_path
from vicbench.rl.evaluation import evaluate

sb3 = pytest.importorskip("stable_baselines3")

FAST = ["--episode-seconds", "1", "--eval-seconds", "0.5", "--learning-starts", "50", "--no-progress"]


def _args(out: Path, steps: int, *extra: str) -> list[str]:
    head = ["train", "--algo", "sac", "--condition", "random", "--steps", str(steps), "--seed", "3", "--envs", "1"]
    return [*head, "--out", str(out), *FAST, *extra]


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "evaluations.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_train_end_to_end_saves_a_model_that_reproduces_its_final_evaluation(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(_args(out, 300, "--eval-every", "150", "--eval-episodes", "2", "--checkpoint-every", "100")) == 0
    assert "trained 300 decisions" in capsys.readouterr().out
    meta = json.loads((out / "model.json").read_text())
    assert meta["steps"] == 300 and meta["algo"] == "SAC" and meta["obs_scales"] == OBS_SCALES
    assert meta["train_config"] == from_mapping(TrainConfig, meta["train_config"]).to_dict()
    assert meta["versions"]["vicbench"] == vicbench.__version__ and meta["env_params"]["decision_every"] == 20
    assert meta["hours_of_experience"] == pytest.approx(300 * 0.02 / 3600)
    rows = _rows(out)
    assert [int(r["steps"]) for r in rows] == [150, 150, 300, 300]
    assert {int(r["seed"]) for r in rows} == {1_000_000, 1_000_001}  # held out: never a training seed
    state = json.loads((out / "checkpoint" / "state.json").read_text())
    assert state["steps"] == 300 and sorted(os.listdir(out / "checkpoint")) == [
        "model-300.zip",
        "replay-300.pkl",
        "state.json",
    ]

    # The saved model, loaded fresh, replays the final evaluation exactly (same returns, bit for bit).
    model = sb3.SAC.load(str(out / "model.zip"), device="cpu")
    again = evaluate(
        lambda o: model.predict(o, deterministic=True)[0],
        lambda c: make_rl_env(c, decision_every=20, max_episode_seconds=0.5),
        ["random"],
        [1_000_000, 1_000_001],
    )
    assert [r["return"] for r in again] == [float(r["return"]) for r in rows[2:]]

    # ... and as the benchmark policy "RL" it gives the model's actions, held for 20 ticks at decision_every=1.
    env = gym.make(vicbench.ENV_IDS["disturbed"], max_episode_seconds=0.1)
    policy = make_policy("RL", env, path=str(out / "model.zip"))
    obs, _ = env.reset(seed=5)
    policy.reset(seed=5)
    first = policy.act(obs)
    a = np.clip(model.predict(rl_observation_vector(obs), deterministic=True)[0], -1, 1)
    np.testing.assert_array_equal(first, 200.0 + 0.5 * (a.astype(np.float64) + 1.0) * 800.0)
    for _ in range(19):
        obs, *_ = env.step(first)
        np.testing.assert_array_equal(policy.act(obs), first)


def test_a_killed_run_resumes_from_its_checkpoint(tmp_path):
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "vicbench.cli",
        *_args(out, 500, "--checkpoint-every", "100", "--eval-every", "250"),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    state = out / "checkpoint" / "state.json"
    deadline = time.monotonic() + 240
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if state.is_file() and json.loads(state.read_text())["steps"] >= 200:
                break
            time.sleep(0.2)
        assert proc.poll() is None, "the run ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
        proc.stdout.close()
        proc.stderr.close()
    killed_at = json.loads(state.read_text())["steps"]
    assert 200 <= killed_at < 500 and not (out / "model.zip").exists()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert f"resumed at {killed_at}" in done.stdout
    meta = json.loads((out / "model.json").read_text())
    assert meta["steps"] == 500
    steps = [int(r["steps"]) for r in _rows(out)]
    assert steps == sorted(steps) and steps.count(250) <= 1 and steps[-1] == 500


def test_a_rerun_with_another_config_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(_args(out, 60, "--eval-episodes", "0")) == 0
    capsys.readouterr()
    assert main([*_args(out, 60, "--eval-episodes", "0"), "--seed", "4"]) == 2  # the last --seed wins
    err = capsys.readouterr().err
    assert "different config" in err and "seed" in err


@pytest.mark.parametrize("algo", ["ppo", "td3"])
def test_other_algorithms_train_and_load(tmp_path, algo):
    out = tmp_path / algo
    args = _args(out, 64, "--eval-episodes", "1")
    args[args.index("sac")] = algo
    if algo == "ppo":  # two environment processes (SubprocVecEnv)
        args[args.index("--envs") + 1] = "2"
    assert main(args) == 0
    meta = json.loads((out / "model.json").read_text())
    assert meta["algo"] == algo.upper() and meta["steps"] >= 64
    assert meta["train_config"]["envs"] == (2 if algo == "ppo" else 1)
    env = gym.make(vicbench.ENV_IDS["nominal"], decision_every=20, max_episode_seconds=0.1)
    k = make_policy("RL", env, path=str(out / "model.zip")).act(env.reset(seed=0)[0])
    assert k.shape == (3,) and np.all((k >= 200.0) & (k <= 1000.0))


def test_bad_train_arguments_are_config_errors(tmp_path, capsys):
    assert main(_args(tmp_path / "x", 10, "--envs", "0")) == 2
    assert "train.envs" in capsys.readouterr().err
    assert main([*_args(tmp_path / "y", 10)[:4], "storm", *_args(tmp_path / "y", 10)[5:]]) == 2
    assert "train.condition" in capsys.readouterr().err


def test_the_shipped_rl_policy_loads_and_acts():
    path = shipped_model_path()
    assert path.is_file() and path.stat().st_size < 5_000_000
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["command"].startswith("vicbench train ") and meta["steps"] > 0 and meta["wall_s"] > 0
    env = gym.make(vicbench.ENV_IDS["disturbed"], max_episode_seconds=0.5)
    for name in ("RL", "RL+shield"):
        policy = make_policy(name, env)
        obs, _ = env.reset(seed=0)
        policy.reset(seed=0)
        while True:
            k = policy.act(obs)
            assert k.shape == (3,) and np.all((k >= 200.0) & (k <= 1000.0))
            obs, _, terminated, truncated, _ = env.step(k)
            if terminated or truncated:
                break
