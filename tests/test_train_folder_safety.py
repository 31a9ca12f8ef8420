"""`vicbench train` and its folder: plain names only, nothing outside read or removed, one train at a time.

Also the named errors that replace tracebacks: ``--out`` a file or unwritable, a damaged
checkpoint zip, ``state.json`` without ``model``, a missing replay file, a dead env worker.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from vicbench.cli import main

pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[1]
FAST = ["--episode-seconds", "1", "--eval-seconds", "0.5", "--learning-starts", "50", "--no-progress"]
STEPS = 100


def _args(out: Path, steps: int = STEPS, *extra: str) -> list[str]:
    head = ["train", "--algo", "sac", "--condition", "random", "--steps", str(steps), "--seed", "3", "--envs", "1"]
    return [*head, "--out", str(out), *FAST, "--eval-episodes", "0", "--checkpoint-every", "100", *extra]


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """A finished 100-step SAC run: config.json, checkpoint/{state.json, model-100.zip, replay-100.pkl}."""
    out = tmp_path_factory.mktemp("trained") / "run"
    assert main(_args(out)) == 0
    assert sorted(os.listdir(out / "checkpoint")) == ["model-100.zip", "replay-100.pkl", "state.json"]
    return out


def _copy(trained: Path, tmp_path: Path) -> Path:
    out = tmp_path / "run"
    shutil.copytree(trained, out, ignore=shutil.ignore_patterns(".vicbench.lock"))
    return out


def _state(out: Path) -> dict:
    return json.loads((out / "checkpoint" / "state.json").read_text())


def _write_state(out: Path, state: dict) -> None:
    (out / "checkpoint" / "state.json").write_text(json.dumps(state))


def test_a_crafted_state_json_loads_and_deletes_nothing_outside_the_checkpoint(trained, tmp_path, capsys):
    out = _copy(trained, tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.copy(out / "checkpoint" / "model-100.zip", elsewhere / "foreign.zip")  # a loadable model, outside
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    absolute = elsewhere / "absolute.txt"
    absolute.write_text("keep me too")
    state = _state(out)
    state["files"] = {"model": str(elsewhere / "foreign.zip"), "replay": "../../victim.txt"}
    _write_state(out, state)
    capsys.readouterr()
    assert main(_args(out)) == 2
    err = capsys.readouterr().err
    assert "state.json" in err and "plain name inside checkpoint/" in err and "files.model" in err
    state["files"] = {"model": "model-100.zip", "replay": "replay-100.pkl", "old": str(absolute)}
    _write_state(out, state)
    assert main(_args(out)) == 2
    assert "unknown entry 'old'" in capsys.readouterr().err
    assert victim.read_text() == "keep me" and absolute.read_text() == "keep me too"
    assert (elsewhere / "foreign.zip").is_file()


@pytest.mark.parametrize(
    "change, message",
    [
        ({"files": {"replay": "replay-100.pkl"}}, "naming the 'model' file"),
        ({"steps": "100"}, "'steps' must be an integer"),
        ({"files": ["model-100.zip"]}, "'files' must be an object"),
        ({"files": {"model": "sub/model-100.zip"}}, "'files.model' must be 'model-100.zip'"),
        ({"wall_s": "x"}, "'wall_s' must be a number"),
    ],
)
def test_a_malformed_state_json_is_a_named_error(trained, tmp_path, capsys, change, message):
    out = _copy(trained, tmp_path)
    _write_state(out, {**_state(out), **change})
    capsys.readouterr()
    assert main(_args(out)) == 2
    err = capsys.readouterr().err
    assert "vicbench: error: checkpoint:" in err and message in err and "to start over" in err


def test_a_checkpoint_folder_that_is_a_link_is_refused(trained, tmp_path, capsys):
    out = _copy(trained, tmp_path)
    moved = tmp_path / "moved"
    (out / "checkpoint").rename(moved)
    (out / "checkpoint").symlink_to(moved)
    capsys.readouterr()
    assert main(_args(out)) == 2
    assert "not a folder of this run" in capsys.readouterr().err
    assert sorted(os.listdir(moved)) == ["model-100.zip", "replay-100.pkl", "state.json"]


def test_a_corrupted_checkpoint_zip_is_a_named_error(trained, tmp_path, capsys):
    out = _copy(trained, tmp_path)
    (out / "checkpoint" / "model-100.zip").write_bytes(b"PK\x03\x04 not really a zip")
    capsys.readouterr()
    assert main(_args(out)) == 2
    err = capsys.readouterr().err
    assert "cannot load" in err and "model-100.zip" in err and "to start over" in err


def test_a_missing_replay_file_is_a_named_error(trained, tmp_path, capsys):
    out = _copy(trained, tmp_path)
    (out / "checkpoint" / "replay-100.pkl").unlink()
    capsys.readouterr()
    assert main(_args(out)) == 2
    err = capsys.readouterr().err
    assert "'replay-100.pkl', which is missing" in err and ".pkl.pkl" not in err


def test_out_naming_an_existing_file_is_refused_and_the_file_untouched(tmp_path, capsys):
    out = tmp_path / "notes.txt"
    out.write_text("mine")
    assert main(_args(out)) == 2
    assert "is an existing file" in capsys.readouterr().err
    assert out.read_text() == "mine"


def test_an_unwritable_out_is_a_named_error(tmp_path, capsys, monkeypatch):
    import vicbench.rl.train as train_module

    def read_only(path, text):
        raise OSError(errno.EROFS, "Read-only file system", str(path))

    monkeypatch.setattr(train_module, "atomic_write_text", read_only)
    assert main(_args(tmp_path / "run")) == 2
    err = capsys.readouterr().err
    assert "vicbench: error: train: cannot write in" in err and "Read-only file system" in err


def test_a_second_train_on_a_locked_out_is_refused_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    fd = os.open(out / ".vicbench.lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running train holds it
        assert main(_args(out)) == 2
        assert "in use by another vicbench train" in capsys.readouterr().err
        assert sorted(os.listdir(out)) == [".vicbench.lock"]
    finally:
        os.close(fd)


def test_a_symlinked_lock_file_is_refused_and_its_target_untouched(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious content")
    (out / ".vicbench.lock").symlink_to(victim)
    assert main(_args(out)) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert victim.read_text() == "precious content" and sorted(os.listdir(out)) == [".vicbench.lock"]


def _children(pid: int) -> list[int]:
    found: list[int] = []
    with contextlib.suppress(OSError):
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/children") as fh:
                found.extend(int(child) for child in fh.read().split())
    return found


def _cmdline(pid: int) -> str:
    with contextlib.suppress(OSError), open(f"/proc/{pid}/cmdline", "rb") as fh:
        return fh.read().replace(b"\0", b" ").decode(errors="replace")
    return ""


def test_a_killed_env_worker_is_a_named_error_and_the_checkpoint_is_kept(tmp_path):
    out = tmp_path / "run"
    args = _args(out, 5000, "--checkpoint-every", "50")
    args[args.index("--envs") + 1] = "2"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "vicbench.cli", *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    state = out / "checkpoint" / "state.json"
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None and not state.is_file():
            time.sleep(0.2)
        assert proc.poll() is None and state.is_file(), "training did not reach its first checkpoint"
        # SubprocVecEnv's workers are the children of the forkserver (a child of the trainer)
        servers = [p for p in _children(proc.pid) if "multiprocessing.forkserver" in _cmdline(p)]
        workers = [w for p in servers for w in _children(p)]
        assert len(workers) == 2, f"expected two env workers, found {workers}"
        os.kill(workers[-1], signal.SIGKILL)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    text = err.decode(errors="replace")
    assert proc.returncode == 2, text[-3000:]
    assert "an environment worker process died" in text and "rerun the same command to resume" in text
    assert "Traceback" not in text
    assert json.loads(state.read_text())["steps"] >= 50
