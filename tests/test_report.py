"""``vicbench report`` rebuilds tables from a run folder's files and never writes outside the folder."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import fake_suite_file

from vicbench.cli import main


def _files_outside(root: Path, inside: Path) -> set[Path]:
    return {p for p in root.rglob("*") if inside not in p.parents and p != inside}


@pytest.mark.parametrize("where", ["relative", "absolute"])
def test_a_crafted_run_folder_cannot_make_report_write_outside_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], where: str
) -> None:
    out = tmp_path / "nested" / "run"
    assert main(["run", "--suite", str(fake_suite_file(tmp_path, figures=True)), "--out", str(out),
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
