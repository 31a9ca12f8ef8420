"""Curve CSVs of `vicbench train` runs, the hours-to-match search, and the long-run driver's staging."""

from __future__ import annotations

import csv
import importlib.util
import json
import math
import sys
from pathlib import Path

import pytest

from vicbench.rl.config import TrainConfig
from vicbench.rl.curves import CURVE_COLUMNS, curve_rows, first_reaching, read_curve, write_curve
from vicbench.rl.evaluation import EVAL_COLUMNS


def _run_dir(tmp_path: Path) -> Path:
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps(TrainConfig(algo="sac", seed=7, residual="OS").to_dict()))
    rows = [  # steps, condition, seed, return, rmse, success, stop, tank_min
        (100, "nominal", 1, -10.0, 4.0, True, False, 0.40),
        (100, "nominal", 2, -20.0, 6.0, False, True, 0.42),
        (100, "random", 1, -30.0, math.nan, False, True, 0.41),
        (200, "nominal", 1, -5.0, 2.0, True, False, 0.45),
        (200, "nominal", 2, -7.0, 3.0, True, False, 0.47),
        (200, "random", 1, -9.0, 5.0, True, False, 0.43),
    ]
    with (run / "evaluations.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(EVAL_COLUMNS))
        w.writeheader()
        for steps, cond, seed, ret, rmse, ok, stop, tank in rows:
            w.writerow(
                {
                    "steps": steps,
                    "hours": steps * 0.02 / 3600,
                    "condition": cond,
                    "seed": seed,
                    "return": ret,
                    "force_rmse_z": rmse,
                    "success": ok,
                    "safety_stop": stop,
                    "tank_below_eps_steps": 0,
                    "tank_min": tank,
                    "completed_fraction": 1.0,
                }
            )
    return run


def test_curve_rows_are_episode_means_per_evaluation_and_condition(tmp_path):
    rows = curve_rows(_run_dir(tmp_path))
    assert [(r["decisions"], r["condition"]) for r in rows] == [
        (100, "nominal"),
        (100, "random"),
        (200, "nominal"),
        (200, "random"),
    ]
    first = rows[0]
    assert first["algo"] == "sac" and first["variant"] == "residual-OS" and first["seed"] == 7
    assert first["force_rmse_z"] == 5.0 and first["success_rate"] == 0.5 and first["safety_stops"] == 1
    assert first["tank_min"] == pytest.approx(0.41) and first["return"] == -15.0 and first["episodes"] == 2
    assert math.isnan(rows[1]["force_rmse_z"]) and rows[1]["safety_stops"] == 1
    assert rows[2]["hours"] == pytest.approx(200 * 0.02 / 3600)
    path = tmp_path / "rl_curve_x.csv"
    write_curve(tmp_path / "run", path)
    back = read_curve(path)
    assert list(back[0]) == list(CURVE_COLUMNS)
    assert [r["force_rmse_z"] for r in back if not math.isnan(r["force_rmse_z"])] == [5.0, 2.5, 5.0]


def test_first_reaching_finds_the_first_point_at_or_below_the_target():
    assert first_reaching([0.1, 0.2, 0.3], [9.0, 7.0, 7.5], 7.0) == 0.2
    assert first_reaching([0.1, 0.2], [math.nan, 3.0], 5.0) == 0.2
    assert first_reaching([0.1, 0.2], [9.0, 8.0], 7.0) is None


def _driver():
    path = Path(__file__).resolve().parent.parent / "experiments" / "rl_long_runs.py"
    spec = importlib.util.spec_from_file_location("rl_long_runs", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["rl_long_runs"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def test_the_long_run_driver_stages_every_run_to_whole_rollouts_and_its_exact_budget():
    d = _driver()
    runs = d.plan(1_000_000, 200_000, [0, 1, 2], None)
    assert [r.name for r in runs[:3]] == ["ppo-s0", "sac-s0", "sac-residual-OS-s0"] and len(runs) == 9
    for run in runs:
        steps = [d.stage_steps(run, f, 2, 1024) for f in d.STAGES]
        assert steps == sorted(steps) and steps[-1] == run.steps
        unit = 2048 if run.algo == "ppo" else 2
        assert all(s % unit == 0 for s in steps[:-1])
        cmd = d.command(run, steps[0], d.argparse.Namespace(**_ns()), 2)
        # everything but --steps is the same at every stage, so each stage resumes the same run
        assert cmd[:6] == d.command(run, steps[-1], d.argparse.Namespace(**_ns()), 2)[:6]
        assert cmd[cmd.index("--eval-every") + 1] == str(run.steps // 20)
    assert [r.name for r in d.plan(10, 10, [0], {"sac-residual-OS"})] == ["sac-residual-OS-s0"]


def _ns():
    return {
        "runs_dir": Path("runs/x"),
        "eval_episodes": 5,
        "n_steps": 1024,
        "eval_seconds": None,
        "episode_seconds": None,
        "learning_starts": None,
    }
