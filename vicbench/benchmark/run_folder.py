"""Guarding a run folder: one run at a time, one configuration per folder, never a stranger's folder.

:func:`claim_run_folder` is what :func:`~vicbench.benchmark.runner.run_suite`
does before writing anything:

* ``--out`` naming a file, or a non-empty folder that holds no vicbench
  ``config.json``, is refused (a user's own ``config.json``/``summary.csv`` is
  never overwritten);
* a folder whose ``config.json`` records a different configuration (suite,
  the content of the files it names, the vicbench version) is refused with a
  message naming every difference; ``workers``, ``start_method``, ``figures``
  and ``description`` may change between runs (results do not depend on them);
* the folder is locked (``.vicbench.lock``, an OS advisory lock released when
  the process ends, however it ends) for as long as the run owns it: a second
  run, or a ``report``, on the same folder meanwhile is refused.

:func:`extend_run_folder` lets a grown suite (more seeds, policies,
conditions) run into the folder of a smaller one. :func:`describe_changes` is
the one way a folder's stored configuration is compared with a new one
(here and in :mod:`vicbench.benchmark.sweep.run`).
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from vicbench import __version__
from vicbench.benchmark.dependencies import dependency_digests
from vicbench.benchmark.episode_task import suite_tasks
from vicbench.benchmark.report import read_config, read_config_document, write_config
from vicbench.benchmark.suite import SuiteConfig
from vicbench.errors import ConfigError, DataFormatError
from vicbench.io_atomic import to_jsonable

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "EXECUTION_FIELDS",
    "LOCK_FILE",
    "RESULT_NEUTRAL_KEYS",
    "check_extension",
    "claim_run_folder",
    "config_differences",
    "describe_changes",
    "extend_run_folder",
    "lock_run_folder",
    "suite_inputs",
]

LOCK_FILE: str = ".vicbench.lock"
RESULT_NEUTRAL_KEYS: tuple[str, ...] = ("workers", "start_method", "figures", "description")
"""Suite fields that may differ between runs sharing a folder (they do not change any result)."""
EXECUTION_FIELDS: tuple[str, ...] = ("workers", "start_method")
"""Suite fields that say how to run, not what: ``--extend`` and a sweep's resume ignore their changes."""

_RUN_ENTRIES = {
    "config.json",
    "episodes",
    "episodes.csv",
    "summary.csv",
    "summary.md",
    "windows.csv",
    "figures",
    LOCK_FILE,
}


def suite_inputs(suite: SuiteConfig) -> dict[str, str]:
    """SHA-256 of every file the suite's settings name, and the vicbench version (``"vicbench"`` key)."""
    names = [p.name for p in suite.policies]
    digests = dependency_digests(suite.env_kwargs, suite.condition_kwargs, [p.params for p in suite.policies])
    for name in names:
        digests.update(dependency_digests(policy_name=name))
    return {**dict(sorted(digests.items())), "vicbench": __version__}


def _short(value: Any) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= 80 else text[:77] + "..."


def describe_changes(old: Any, new: Any, path: str = "", *, ignore: tuple[str, ...] = ()) -> list[str]:
    """``"field: old -> new"`` for every leaf that differs between two JSON documents (``ignore``: top-level keys)."""
    if isinstance(old, dict) and isinstance(new, dict):
        out: list[str] = []
        for k in sorted(set(old) | set(new), key=str):
            if not path and k in ignore:
                continue
            sub = f"{path}.{k}" if path else str(k)
            if k not in old:
                out.append(f"{sub}: (absent) -> {_short(new[k])}")
            elif k not in new:
                out.append(f"{sub}: {_short(old[k])} -> (absent)")
            else:
                out.extend(describe_changes(old[k], new[k], sub))
        return out
    if old != new:
        return [f"{path or '(top)'}: {_short(old)} -> {_short(new)}"]
    return []


def _changed_inputs(old: dict[str, str], new: dict[str, str]) -> list[str]:
    """One line per named file (or the vicbench version) whose digest differs."""
    diffs = []
    for name in sorted(set(old) | set(new)):
        a, b = old.get(name), new.get(name)
        if a == b:
            continue
        if name == "vicbench":
            diffs.append(f"vicbench version: {a} -> {b}")
        elif a is None or b is None:
            use = ("not used" if a is None else "used", "not used" if b is None else "used")
            diffs.append(f"file {name!r}: {use[0]} -> {use[1]}")
        else:
            diffs.append(f"file {name!r}: its content changed since the folder's run")
    return diffs


def config_differences(stored: dict[str, Any], suite: SuiteConfig, inputs: dict[str, str]) -> list[str]:
    """One line per difference (folder's value -> this run's) between a folder's ``config.json`` and this run."""
    old_suite = stored.get("suite") if isinstance(stored.get("suite"), dict) else {}
    # Compared as JSON values, as the folder stored them (a tuple here is a list there).
    new_suite = json.loads(json.dumps(to_jsonable(suite.to_dict()), sort_keys=True))
    diffs = describe_changes(old_suite, new_suite, ignore=RESULT_NEUTRAL_KEYS)
    old_inputs = stored.get("inputs") if isinstance(stored.get("inputs"), dict) else None
    if old_inputs is not None:
        diffs.extend(_changed_inputs(old_inputs, inputs))
    return diffs


def _read_run_config(run_dir: Path) -> dict[str, Any] | None:
    try:
        doc = read_config_document(run_dir)
    except DataFormatError:
        return None
    return doc if doc is not None and doc.get("format") == "vicbench.run_config" else None


def check_run_folder(run_dir: Path, suite: SuiteConfig, inputs: dict[str, str]) -> None:
    """Refuse a file, a stranger's non-empty folder or a folder of another configuration (``ConfigError``)."""
    if run_dir.exists() and not run_dir.is_dir():
        raise ConfigError(f"--out: {str(run_dir)!r} is an existing file, not a run folder; choose another --out")
    if not run_dir.is_dir():
        ancestor = run_dir.parent
        while not ancestor.exists() and ancestor != ancestor.parent:
            ancestor = ancestor.parent
        if not ancestor.is_dir():
            raise ConfigError(f"--out: {str(run_dir)!r} cannot be created: {str(ancestor)!r} is a file, not a folder")
        return
    entries = {p.name for p in run_dir.iterdir()}
    if not entries or (entries <= {LOCK_FILE, "episodes"} and not any((run_dir / "episodes").glob("*"))):
        return
    doc = _read_run_config(run_dir)
    if doc is None:
        raise ConfigError(
            f"--out: {str(run_dir)!r} is a non-empty folder that is not a vicbench run folder "
            f"(no vicbench config.json; it holds {', '.join(sorted(entries)[:5])}); "
            "nothing was written: choose an empty or new folder"
        )
    diffs = config_differences(doc, suite, inputs)
    if diffs:
        raise ConfigError(
            f"--out: {str(run_dir)!r} holds a run of a different configuration (folder -> now: {'; '.join(diffs)}); "
            "a folder never mixes configurations: use another --out"
        )


@contextlib.contextmanager
def lock_run_folder(run_dir: str | Path) -> Iterator[None]:
    """Hold ``RUN_DIR/.vicbench.lock`` (exclusive, non-blocking) for the body; ``ConfigError`` if held elsewhere."""
    run_dir = Path(run_dir)
    path = run_dir / LOCK_FILE
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise ConfigError(f"--out: cannot create or lock {str(run_dir)!r} ({exc.strerror or exc})") from exc
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                owner = ""
                with contextlib.suppress(OSError, ValueError):
                    owner = f" (pid {int(os.pread(fd, 32, 0).decode().strip() or 0)})"
                raise ConfigError(
                    f"--out: {str(run_dir)!r} is in use by another vicbench run{owner}; wait for it to end "
                    "or use another folder"
                ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # releases the lock


@contextlib.contextmanager
def claim_run_folder(run_dir: str | Path, suite: SuiteConfig) -> Iterator[dict[str, str]]:
    """Check ``run_dir`` for ``suite`` (see the module doc), then lock it for the body; yields the inputs."""
    run_dir = Path(run_dir)
    inputs = suite_inputs(suite)
    check_run_folder(run_dir, suite, inputs)  # before creating anything
    with lock_run_folder(run_dir):
        check_run_folder(run_dir, suite, inputs)  # again, now that no other run can change it
        yield inputs


def check_extension(run_dir: Path, doc: dict[str, Any], suite: SuiteConfig, inputs: dict[str, str]) -> None:
    """Every episode the folder's configuration has is in ``suite``, unchanged (same key, same fingerprint)."""
    old_suite = read_config(run_dir)
    assert old_suite is not None  # the caller read the document
    old_inputs = doc.get("inputs") if isinstance(doc.get("inputs"), dict) else {}
    changed = [k for k, v in old_inputs.items() if inputs.get(k) != v]
    if changed:
        what = ", ".join("the vicbench version" if k == "vicbench" else f"file {k!r}" for k in changed)
        raise ConfigError(
            f"--extend: {run_dir} cannot be extended: {what} changed since its episodes ran; choose another --out"
        )
    new_tasks = {t.key: t.fingerprint() for t in suite_tasks(suite)}
    lost = [t.key for t in suite_tasks(old_suite) if new_tasks.get(t.key) != t.fingerprint()]
    if lost:
        changes = describe_changes(old_suite.to_dict(), suite.to_dict(), ignore=EXECUTION_FIELDS)
        raise ConfigError(
            f"--extend only adds episodes, but {len(lost)} episode(s) of {run_dir} would change or be dropped "
            f"(e.g. {lost[0]}; changed: {'; '.join(changes[:6]) or 'the episodes'}); choose another --out"
        )


def extend_run_folder(run_dir: str | Path, suite: SuiteConfig) -> bool:
    """Let ``suite`` run into a folder of a smaller suite: check, then record ``suite`` as the folder's config.

    A no-op (``False``) when the folder has no config yet. Otherwise every episode of the folder's suite
    must be in ``suite`` with the same key and fingerprint, and no file the folder's suite named (nor the
    vicbench version) may have changed; then ``config.json`` is rewritten for ``suite`` (``True``), and
    :func:`~vicbench.benchmark.runner.run_suite` resumes the folder and runs only the new episodes.

    Raises:
        ConfigError: the new suite would change or drop episodes already in the folder (named).
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        return False
    with lock_run_folder(run_dir):
        doc = read_config_document(run_dir)
        if doc is None:
            return False
        inputs = suite_inputs(suite)
        check_extension(run_dir, doc, suite, inputs)
        write_config(run_dir, suite, inputs)
    return True
