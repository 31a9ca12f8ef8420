"""Tables and figures of a run directory, (re)built from the saved episode files alone.

:func:`write_report` is what ``vicbench report RUN_DIR`` runs and what the
runner calls at the end of a run: nothing is re-simulated. Every output is
written atomically.
"""

from __future__ import annotations

import datetime as _dt
import importlib.metadata
import json
import platform
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from vicbench.benchmark.episode_task import suite_tasks
from vicbench.benchmark.figures import episode_figure, summary_figure
from vicbench.benchmark.store import StoredEpisode, check_episode_key, episode_state, stored_episodes
from vicbench.benchmark.suite import SuiteConfig, changed_from_builtin
from vicbench.benchmark.tables import episodes_frame, summary_frame, summary_markdown, windows_frame
from vicbench.config_loading import from_mapping
from vicbench.errors import ConfigError, DataFormatError
from vicbench.io_atomic import atomic_write_bytes, atomic_write_text, to_jsonable

__all__ = [
    "CONFIG_FILE",
    "FIGURES_DIR",
    "RECORDED_PACKAGES",
    "Report",
    "package_versions",
    "read_config",
    "read_config_document",
    "write_config",
    "write_report",
]

CONFIG_FILE: str = "config.json"
FIGURES_DIR: str = "figures"

RECORDED_PACKAGES: tuple[str, ...] = (
    "vicbench",
    "numpy",
    "scipy",
    "gymnasium",
    "mujoco",
    "pin",
    "qpsolvers",
    "clarabel",
    "scikit-learn",
    "pandas",
    "matplotlib",
)
"""Distributions whose versions are recorded (``None`` when not installed)."""


def package_versions() -> dict[str, str | None]:
    """``{"python": ..., "platform": ..., <distribution>: version or None}`` (no package is imported)."""
    out: dict[str, str | None] = {"python": sys.version.split()[0], "platform": platform.platform()}
    for name in RECORDED_PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


@dataclass
class Report:
    """What :func:`write_report` wrote.

    Attributes:
        run_dir: the run directory.
        episodes: the episodes table (validated).
        summary: the summary table (validated).
        markdown: content of ``summary.md``.
        windows: the per disturbance window table (validated).
        files: every file written.
        missing: keys of suite episodes with no finished result.
        damaged: one line per damaged episode file (naming it); those episodes count as missing.
    """

    run_dir: Path
    episodes: pd.DataFrame
    summary: pd.DataFrame
    markdown: str
    windows: pd.DataFrame
    files: list[Path] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    damaged: list[str] = field(default_factory=list)


CONFIG_FORMAT: str = "vicbench.run_config"


def write_config(run_dir: str | Path, suite: SuiteConfig, inputs: dict[str, str] | None = None) -> Path:
    """Write ``config.json``: the full suite, each condition's merged ``gym.make`` keyword arguments, the digests
    of the files it names, package versions, the time (UTC)."""
    path = Path(run_dir) / CONFIG_FILE
    doc = {
        "format": CONFIG_FORMAT,
        "version": 1,
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "suite": suite.to_dict(),
        "resolved_env_ids": suite.resolved_env_ids,
        # what each condition's gym.make receives: condition_kwargs merged over env_kwargs, params key by key
        "resolved_env_kwargs": {c: to_jsonable(suite.kwargs_for(c)) for c in suite.conditions},
        "inputs": dict(inputs or {}),
        "versions": package_versions(),
    }
    atomic_write_text(path, json.dumps(doc, indent=2) + "\n")
    return path


def read_config_document(run_dir: str | Path) -> dict[str, Any] | None:
    """The JSON document of ``config.json`` (``None`` if the file does not exist).

    Raises:
        DataFormatError: the file cannot be read or is not a JSON object.
    """
    path = Path(run_dir) / CONFIG_FILE
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DataFormatError(f"{path}: not a readable run config ({exc})") from exc
    if not isinstance(doc, dict):
        raise DataFormatError(f"{path}: not a readable run config (a JSON {type(doc).__name__}, not an object)")
    return doc


def read_config(run_dir: str | Path) -> SuiteConfig | None:
    """The suite of ``config.json`` (``None`` if the file does not exist)."""
    doc = read_config_document(run_dir)
    if doc is None:
        return None
    path = Path(run_dir) / CONFIG_FILE
    try:
        return from_mapping(SuiteConfig, doc["suite"], source=str(path))
    except (KeyError, TypeError, ConfigError) as exc:
        raise DataFormatError(f"{path}: not a readable run config ({exc})") from exc


def _collect(run_dir: Path, suite: SuiteConfig | None) -> tuple[list[StoredEpisode], list[str], list[str]]:
    damaged: list[str] = []
    if suite is None:
        return stored_episodes(run_dir, damaged), [], damaged
    found, missing = [], []
    for task in suite_tasks(suite):
        stored, why = episode_state(run_dir, task)
        if stored is None:
            missing.append(task.key)
            if why:
                damaged.append(why)
        else:
            found.append(stored)
    return found, missing, damaged


def _title(suite: SuiteConfig | None) -> str:
    """``Benchmark summary: default``, or ``... default (changed: policies, seeds)`` after command-line overrides."""
    if suite is None:
        return "Benchmark summary"
    changed = changed_from_builtin(suite)
    return f"Benchmark summary: {suite.name}" + (f" (changed: {', '.join(changed)})" if changed else "")


def write_report(run_dir: str | Path, *, suite: SuiteConfig | None = None, figures: bool | None = None) -> Report:
    """Write ``episodes.csv``, ``summary.csv``, ``summary.md``, ``windows.csv``, ``figures/*.png`` from ``episodes/``.

    Args:
        run_dir: the run directory.
        suite: the suite whose episodes to tabulate, in its order; default the
            one of ``config.json``, or every stored episode if there is none.
        figures: render figures (default the suite's ``figures`` flag, True without a suite).

    Raises:
        DataFormatError: no finished episode, or a malformed ``config.json``.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise DataFormatError(f"{run_dir}: run directory not found")
    suite = suite if suite is not None else read_config(run_dir)
    stored, missing, damaged = _collect(run_dir, suite)
    if not stored:
        extra = f" ({len(damaged)} damaged: {'; '.join(damaged[:3])})" if damaged else ""
        raise DataFormatError(f"{run_dir}: no finished episode found under episodes/{extra}")
    episodes = episodes_frame(s.row for s in stored)
    policies = [p.label for p in suite.policies] if suite else None
    conditions = list(suite.conditions) if suite else None
    summary = summary_frame(episodes, policies=policies, conditions=conditions)
    title = _title(suite)
    markdown = summary_markdown(summary, title=title, episodes=episodes)
    if missing:
        markdown += "\n## Missing episodes\n\n" + "\n".join(f"- {k}" for k in missing) + "\n"
    if damaged:
        markdown += "\n## Damaged episode files (rerun them)\n\n" + "\n".join(f"- {d}" for d in damaged) + "\n"
    windows = windows_frame((s.row, s.windows) for s in stored)
    files = [run_dir / "episodes.csv", run_dir / "summary.csv", run_dir / "summary.md", run_dir / "windows.csv"]
    atomic_write_text(files[0], episodes.to_csv(index=False))
    atomic_write_text(files[1], summary.to_csv(index=False))
    atomic_write_text(files[2], markdown)
    atomic_write_text(files[3], windows.to_csv(index=False))
    if figures if figures is not None else (suite.figures if suite else True):
        files += _write_figures(run_dir, stored, summary, policies, conditions, title)
    return Report(run_dir, episodes, summary, markdown, windows, files, missing, damaged)


def _write_figures(
    run_dir: Path,
    stored: list[StoredEpisode],
    summary: pd.DataFrame,
    policies: list[str] | None,
    conditions: list[str] | None,
    title: str,
) -> list[Path]:
    out: list[Path] = []
    fig_dir = run_dir / FIGURES_DIR
    first: dict[tuple[str, str], StoredEpisode] = {}
    for s in stored:
        if s.row["status"] == "ok" and s.record_path is not None:
            first.setdefault((s.task.policy.label, s.task.condition), s)
    for (policy, condition), s in first.items():
        try:
            record = s.load_record()
        except DataFormatError:
            continue
        if record is None:
            continue
        check_episode_key(f"{policy}__{condition}__0")  # validated names only: no path outside figures/
        path = fig_dir / f"{policy}__{condition}.png"
        atomic_write_bytes(path, episode_figure(record, f"{policy} - {condition} (seed {s.row['seed']})"))
        out.append(path)
    path = fig_dir / "summary.png"
    atomic_write_bytes(path, summary_figure(summary, policies=policies, conditions=conditions, title=title))
    out.append(path)
    return out
