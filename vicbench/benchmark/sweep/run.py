"""Running a sweep into a run folder, resumably, refusing to mix configurations; extending a run folder.

:func:`run_sweep` expands the sweep and, holding the folder's lock
(:func:`~vicbench.benchmark.run_folder.lock_run_folder`), checks the folder
and writes ``sweep.json`` (the sweep, its variants and every episode's key)
and ``config.json`` before any episode runs; then it runs the compiled suite
through the runner (which claims the folder as for any suite) on the chosen
backend and writes the grouped summary and figure
(:mod:`~vicbench.benchmark.sweep.report`).

Rerunning on the same folder resumes it: finished episodes are skipped, the
others run. A folder holding a *different* sweep is refused with a
:class:`~vicbench.errors.ConfigError` naming the sweep fields that changed,
unless ``extend=True`` and the new sweep only adds episodes (more seeds, more
grid values, more draws): every episode already in the folder must keep its
key (:func:`~vicbench.benchmark.run_folder.extend_run_folder` does the same for a plain suite's folder).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vicbench.benchmark.backends import Backend
from vicbench.benchmark.report import CONFIG_FILE, read_config_document, write_config
from vicbench.benchmark.run_folder import (
    EXECUTION_FIELDS,
    check_extension,
    check_run_folder,
    describe_changes,
    lock_run_folder,
    suite_inputs,
)
from vicbench.benchmark.runner import EpisodeCallback, SuiteResult, run_suite
from vicbench.benchmark.sweep.config import SweepConfig
from vicbench.benchmark.sweep.plan import SweepPlan, expand_sweep
from vicbench.benchmark.sweep.report import SweepReport, write_sweep_report
from vicbench.errors import ConfigError, DataFormatError
from vicbench.io_atomic import atomic_write_text

__all__ = [
    "SWEEP_FILE",
    "SweepRun",
    "check_sweep_folder",
    "read_sweep_file",
    "run_sweep",
]

SWEEP_FILE: str = "sweep.json"


@dataclass
class SweepRun:
    """Outcome of :func:`run_sweep`: the plan, the runner's result and the sweep report."""

    plan: SweepPlan
    result: SuiteResult
    report: SweepReport | None


def read_sweep_file(run_dir: str | Path) -> dict[str, Any] | None:
    """The folder's ``sweep.json`` document, ``None`` if absent; unreadable raises :class:`DataFormatError`."""
    path = Path(run_dir) / SWEEP_FILE
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DataFormatError(f"{path}: not a readable sweep file ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != "vicbench.sweep" or not isinstance(doc.get("episodes"), dict):
        raise DataFormatError(f"{path}: not a vicbench.sweep file")
    return doc


def _what(doc: dict[str, Any]) -> dict[str, Any]:
    what = {k: v for k, v in doc["sweep"].items() if k not in EXECUTION_FIELDS}
    what["vicbench_version"] = doc.get("vicbench")
    return what


def check_sweep_folder(run_dir: str | Path, plan: SweepPlan, *, extend: bool = False) -> None:
    """Refuse to run ``plan`` into a folder that holds something else (see the module doc).

    Raises:
        ConfigError: the folder holds another sweep (fields named), ``extend`` would change or drop
            episodes already there, or the folder holds a run that is not a sweep.
    """
    run_dir = Path(run_dir)
    old = read_sweep_file(run_dir)
    new = plan.to_dict()
    if old is None:
        if (run_dir / CONFIG_FILE).exists():
            raise ConfigError(f"{run_dir}: holds a run that is not a sweep (no {SWEEP_FILE}); choose another --out")
        return
    changes = describe_changes(_what(old), _what(new))
    same_keys = old["episodes"] == new["episodes"]
    if not changes and same_keys:
        return
    listed = "; ".join(changes[:6]) + (f"; and {len(changes) - 6} more" if len(changes) > 6 else "")
    listed = listed or "the episodes' keys (package or program changed)"
    if not extend:
        raise ConfigError(
            f"{run_dir}: holds a different sweep (changed: {listed}); rerun the same sweep to resume it, "
            "pass --extend (extend=True) to add the new episodes to it, or choose another --out"
        )
    lost = [f for f, k in old["episodes"].items() if new["episodes"].get(f) != k]
    if lost:
        raise ConfigError(
            f"{run_dir}: --extend only adds episodes, but {len(lost)} episode(s) already in the folder would "
            f"change or be dropped (e.g. {lost[0]}; changed: {listed}); choose another --out"
        )


def run_sweep(
    sweep: SweepConfig,
    run_dir: str | Path,
    *,
    backend: Backend | None = None,
    workers: int | None = None,
    progress: bool = True,
    extend: bool = False,
    retry_failed: bool = False,
    on_episode: EpisodeCallback | None = None,
) -> SweepRun:
    """Run (or resume, or with ``extend`` grow) ``sweep`` in ``run_dir``; see the module doc.

    Args:
        sweep: the sweep.
        run_dir: the run folder.
        backend: where episodes run (default: local processes, ``workers`` of them).
        workers: local worker processes, overriding the sweep's ``workers``.
        progress: show the progress bar.
        extend: accept a folder holding a smaller version of this sweep.
        retry_failed: rerun finished episodes whose status is not ok.
        on_episode: called with each finished row (see :func:`~vicbench.benchmark.runner.run_suite`).
    """
    plan = expand_sweep(sweep)
    run_dir = Path(run_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise ConfigError(f"--out: {str(run_dir)!r} is an existing file, not a run folder; choose another --out")
    with lock_run_folder(run_dir):
        check_sweep_folder(run_dir, plan, extend=extend)
        doc = read_config_document(run_dir)
        inputs = suite_inputs(plan.suite)
        if read_sweep_file(run_dir) is None:
            check_run_folder(run_dir, plan.suite, inputs)  # never write into a stranger's folder
        if doc is not None and extend:
            check_extension(run_dir, doc, plan.suite, inputs)
        if doc is None or extend:  # a new folder, one killed before its config, or a grown sweep
            atomic_write_text(run_dir / SWEEP_FILE, json.dumps(plan.to_dict(), indent=1) + "\n")
            write_config(run_dir, plan.suite, inputs)
    result = run_suite(
        plan.suite,
        run_dir,
        workers=workers,
        progress=progress,
        retry_failed=retry_failed,
        on_episode=on_episode,
        backend=backend,
    )
    report = write_sweep_report(run_dir, plan.to_dict()) if result.report is not None else None
    return SweepRun(plan, result, report)
