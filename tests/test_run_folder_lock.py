"""The run folder's lock file: never followed, never truncated; ``report`` names its RUN_DIR, not --out."""

from __future__ import annotations

import fcntl
import os

import pytest

from vicbench.cli import main

RUN = ["run", "--suite", "smoke", "--policies", "LS", "--conditions", "nominal", "--seeds", "1", "--no-progress"]


@pytest.mark.parametrize("command", ["report", "run"])
def test_a_symlinked_lock_file_is_refused_and_its_target_untouched(tmp_path, capsys, command):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious content")
    (run_dir / ".vicbench.lock").symlink_to(victim)
    args = ["report", str(run_dir)] if command == "report" else [*RUN, "--out", str(run_dir)]
    assert main(args) == 2
    assert "is a symbolic link, not a vicbench lock file" in capsys.readouterr().err
    assert victim.read_text() == "precious content"
    assert os.listdir(run_dir) == [".vicbench.lock"]


def test_a_hard_linked_lock_file_is_refused_and_its_target_untouched(tmp_path, capsys):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious content")
    os.link(victim, run_dir / ".vicbench.lock")
    assert main(["report", str(run_dir)]) == 2
    assert "hard-linked" in capsys.readouterr().err
    assert victim.read_text() == "precious content"


def test_report_on_a_folder_in_use_names_run_dir_not_out(tmp_path, capsys):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    fd = os.open(run_dir / ".vicbench.lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        assert main(["report", str(run_dir)]) == 2
    finally:
        os.close(fd)
    err = capsys.readouterr().err
    assert "RUN_DIR:" in err and "in use by another vicbench run" in err and "--out" not in err


def test_an_old_style_pid_record_is_overwritten_in_place_without_truncation(tmp_path):
    from vicbench.folder_lock import PID_WIDTH, lock_folder

    lock = tmp_path / ".vicbench.lock"
    lock.write_text("12\n")
    with lock_folder(tmp_path):
        text = lock.read_text()
    assert len(text) == PID_WIDTH and int(text) == os.getpid()
