"""Outputs that cannot be written (a read-only file system, a full disk) are named errors, not tracebacks."""

from __future__ import annotations

import errno
import tempfile

import pytest

from vicbench.cli import main


@pytest.fixture
def read_only(tmp_path, monkeypatch):
    """``tmp_path`` behaves as a read-only file system: creating a file under it fails with EROFS."""
    real = tempfile.mkstemp

    def mkstemp(*args, **kwargs):
        folder = kwargs.get("dir")
        if folder is not None and str(folder).startswith(str(tmp_path)):
            raise OSError(errno.EROFS, "Read-only file system", str(folder))
        return real(*args, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    return tmp_path


def test_teach_into_a_read_only_folder_is_refused_before_simulating(read_only, capsys):
    out = read_only / "demos"
    assert main(["teach", "--out", str(out), "--demos", "1"]) == 2
    err = capsys.readouterr().err
    assert "vicbench: error: --out: directory: cannot write" in err and "Read-only file system" in err
    assert not out.exists()


def test_a_full_disk_with_one_worker_is_a_named_error(tmp_path, capsys, monkeypatch):
    import yaml
    from fakes.cleaning_env import fake_env_ids

    episodes = tmp_path / "run" / "episodes"
    real = tempfile.mkstemp

    def mkstemp(*args, **kwargs):
        folder = kwargs.get("dir")
        if folder is not None and str(folder).startswith(str(episodes)):
            raise OSError(errno.ENOSPC, "No space left on device", str(folder))
        return real(*args, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    suite = tmp_path / "suite.yaml"
    suite.write_text(
        yaml.safe_dump({"policies": ["LS"], "conditions": ["nominal"], "seeds": 1, "env_ids": fake_env_ids()})
    )
    args = ["run", "--suite", str(suite), "--out", str(tmp_path / "run"), "--workers", "1", "--no-progress"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "vicbench: error:" in err and "No space left on device" in err and "cannot be saved" in err
