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
