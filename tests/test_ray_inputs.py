"""``--backend ray``: an unreachable address is a clear error with nothing written; relative paths resolve on
the driver; a worker running another copy of vicbench refuses instead of running other code."""

from __future__ import annotations

import glob
import os
import tempfile
import textwrap
from pathlib import Path

import pytest

from vicbench.cli import main

ray = pytest.importorskip("ray")

RUN = ["run", "--suite", "smoke", "--conditions", "nominal", "--seeds", "1", "--no-progress", "--no-figures"]


def test_an_unreachable_ray_address_is_a_clear_error_and_nothing_is_written(tmp_path, capsys):
    out = tmp_path / "run"
    args = [*RUN, "--policies", "LS", "--backend", "ray", "--address", "127.0.0.1:1", "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "cannot reach a Ray cluster at '127.0.0.1:1'" in err and "nothing was written" in err
    assert not out.exists()


def test_a_malformed_ray_address_is_a_named_error(tmp_path, capsys):
    args = [*RUN, "--policies", "LS", "--backend", "ray", "--address", "nowhere", "--out", str(tmp_path / "r")]
    assert main(args) == 2
    assert "address: expected 'auto', 'HOST:PORT' or 'ray://HOST:PORT'" in capsys.readouterr().err


def test_relative_policy_and_params_paths_work_on_ray_as_locally(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("relpols.py").write_text(
        textwrap.dedent(
            """
            import numpy as np

            class Cls:
                def __init__(self, env):
                    pass

                def reset(self, seed=None):
                    pass

                def act(self, obs):
                    return np.full(3, 400.0)
            """
        )
    )
    Path("p.yaml").write_text("max_episode_seconds: 0.3\n")  # 300 ticks instead of the default 60 s
    Path("suite.yaml").write_text(
        "policies: [relpols.py:Cls]\nconditions: [nominal]\nseeds: 1\nenv_kwargs: {params: p.yaml}\n"
    )
    before = set(glob.glob(os.path.join(tempfile.gettempdir(), "vicbench-ray-*")))
    args = ["run", "--suite", "suite.yaml", "--no-progress", "--no-figures", "--workers", "1"]
    assert main([*args, "--backend", "ray", "--out", "ray_run"]) == 0, capsys.readouterr().err
    assert main([*args, "--out", "local_run"]) == 0
    import pandas as pd

    ray_rows = pd.read_csv("ray_run/episodes.csv")
    local_rows = pd.read_csv("local_run/episodes.csv")
    assert (ray_rows["status"] == "ok").all() and (local_rows["status"] == "ok").all()
    assert ray_rows["steps"].tolist() == local_rows["steps"].tolist()
    assert local_rows["steps"][0] == 300  # p.yaml's 0.3 s episode at 1 kHz
    assert set(glob.glob(os.path.join(tempfile.gettempdir(), "vicbench-ray-*"))) <= before


def test_a_folder_holding_another_vicbench_is_not_put_on_the_ray_workers_path(tmp_path, monkeypatch):
    from vicbench.benchmark.backends import _driver_pythonpath

    checkout = tmp_path / "checkout"
    (checkout / "vicbench").mkdir(parents=True)
    (checkout / "vicbench" / "__init__.py").write_text("")
    plain = tmp_path / "plugins"
    plain.mkdir()
    monkeypatch.setattr("sys.path", [str(checkout), str(plain), *__import__("sys").path])
    entries = _driver_pythonpath().split(os.pathsep)
    assert str(plain) in entries and str(checkout) not in entries
