"""The benchmark on the real environments: the CLI end to end, plug-ins, and the paper's headline contrasts."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import yaml

import vicbench
from vicbench.benchmark import read_episodes_csv, read_summary_csv
from vicbench.cli import main
from vicbench.metrics import compute_metrics
from vicbench.policies import make_policy

PLUGIN = """
import numpy as np

class Fixed:
    def __init__(self, env, k=450.0):
        self.k = np.full(3, float(k))

    def reset(self, seed=None):
        pass

    def act(self, obs):
        return self.k.copy()
"""


def _install_plugin(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (root / "vb_scenario_plugin.py").write_text(PLUGIN)
    dist = root / "vb_scenario_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: vb-scenario-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[vicbench.policies]\nFixedEP = vb_scenario_plugin:Fixed\n")
    monkeypatch.syspath_prepend(str(root))


def test_cli_end_to_end_on_the_real_environments(tmp_path, monkeypatch, capsys):
    _install_plugin(tmp_path, monkeypatch)
    suite = {
        "name": "scenario",
        "policies": ["LS", "HS", "OS", {"name": "vb_scenario_plugin:Fixed", "params": {"k": 300.0}}, "FixedEP"],
        "conditions": ["nominal", "disturbed"],
        "seeds": 1,
        "env_kwargs": {"max_episode_seconds": 2.5, "decision_every": 5},
        "workers": 1,
        "figures": True,
    }
    path = tmp_path / "suite.yaml"
    path.write_text(yaml.safe_dump(suite))
    out = tmp_path / "run"
    assert main(["run", "--suite", str(path), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "| OS | nominal |" in printed
    for name in ("episodes.csv", "summary.csv", "summary.md", "config.json"):
        assert (out / name).is_file(), name
    assert len(list((out / "figures").glob("*.png"))) >= 10
    episodes = read_episodes_csv(out / "episodes.csv")
    summary = read_summary_csv(out / "summary.csv")
    assert len(episodes) == 10 and (episodes["status"] == "ok").all()
    assert {"Fixed", "FixedEP"} <= set(episodes["policy"])
    for col in ("force_rmse_z", "force_mae_z", "pos_rmse", "peak_force", "completed_fraction", "wiped_fraction"):
        assert np.all(np.isfinite(episodes[col].astype(float))), col
    assert np.isfinite(pd.to_numeric(summary.filter(like="force_rmse_z").iloc[:, 0])).all()
    plugin_k = episodes.loc[episodes["policy"] == "Fixed", "mean_k_x"].astype(float)
    assert np.allclose(plugin_k, 300.0)
    # Re-rendering from saved files gives the same tables.
    assert main(["report", str(out)]) == 0
    assert read_episodes_csv(out / "episodes.csv").equals(episodes)
    sys.modules.pop("vb_scenario_plugin", None)


def _episode(env_id: str, policy: str, seconds: float, **kwargs):
    env = gym.make(env_id, max_episode_seconds=seconds, **kwargs)
    pol = make_policy(policy, env.unwrapped)
    obs, _ = env.reset(seed=0)
    pol.reset(seed=0)
    while True:
        obs, _, term, trunc, _ = env.step(pol.act(obs))
        if term or trunc:
            break
    return compute_metrics(env.unwrapped.episode_record())


def test_os_tracks_the_force_better_than_ls_and_hs_on_the_first_stroke():
    m = {p: _episode(vicbench.ENV_IDS["nominal"], p, 7.0) for p in ("LS", "HS", "OS")}
    assert m["OS"]["force_rmse_z"] < 0.6 * m["LS"]["force_rmse_z"], {p: v["force_rmse_z"] for p, v in m.items()}
    assert m["OS"]["force_rmse_z"] < 0.6 * m["HS"]["force_rmse_z"]
    assert m["LS"]["force_bias_z"] < 0 < m["HS"]["force_bias_z"]  # LS under-presses, HS over-presses
    assert not any(v["safety_stop"] for v in m.values())
    assert m["OS"]["tank_min"] >= 0.4


def test_hs_exceeds_f_max_under_the_table_lift_and_ls_does_not():
    hs = _episode(vicbench.ENV_IDS["disturbed"], "HS", 5.0)
    ls = _episode(vicbench.ENV_IDS["disturbed"], "LS", 5.0)
    assert hs["safety_stop"] and hs["stop_reason"] == "force_limit_z"
    assert 1.5 < hs["stop_time"] < 5.0  # during the first (slow) lift, which starts 1.5 s into stroke 1
    assert not ls["safety_stop"] and ls["peak_force"] < 60.0
    assert math.isfinite(hs["peak_force"]) and hs["peak_force"] > 60.0


def test_environments_doc_metrics_table_is_the_generated_one():
    from vicbench.metrics import metrics_markdown

    doc = (Path(__file__).resolve().parents[1] / "docs/environments.md").read_text()
    start = doc.index("<!-- metrics table")
    block = doc[doc.index("\n", start) + 1 : doc.index("<!-- end of metrics table -->")]
    assert block.strip() == metrics_markdown().strip()


def test_ci_runs_exactly_the_readmes_test_command():
    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text().splitlines()
    commands = [line for line in readme[:25] if line.startswith("python3 -m venv")]
    assert len(commands) == 2, "the README's first screen gives exactly two commands"
    assert commands[0].endswith("vicbench run") and commands[1].endswith("pytest")
    ci = [line for line in (root / ".ci" / "run").read_text().strip().splitlines() if not line.startswith("#")]
    assert ci[:2] == ["set -euo pipefail", 'cd "$(dirname "$0")/.."'], (
        "CI starts in the clone's root and stops at a failure"
    )
    # set -e does not stop inside an && list (a failed install went on to the linters and CI passed): the guard
    assert ci[2] == f"{commands[1]} || exit 1", "CI runs exactly the README's test command and stops at a failure"
    assert ci[3:] == [".venv/bin/ruff check . && .venv/bin/ruff format --check ."], "then the linters, nothing else"
