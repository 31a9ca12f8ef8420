"""The benchmark: suites of policies x conditions x seeds, run resumably, reported as tables and figures.

Usage::

    from vicbench.benchmark import load_suite, run_suite

    suite = load_suite("default")                 # or a YAML path
    result = run_suite(suite, "runs/exp1", workers=4)
    print(result.report.markdown)

What a user calls is exported here; the modules hold the rest:

* :mod:`~vicbench.benchmark.suite` - :class:`SuiteConfig`, :class:`PolicySpec`, :func:`load_suite`.
* :mod:`~vicbench.benchmark.episode_task` - :class:`EpisodeTask`, one episode fully specified.
* :mod:`~vicbench.benchmark.episode` - :func:`run_episode`.
* :mod:`~vicbench.benchmark.runner` - :func:`run_suite` (resume, progress), :class:`SuiteResult`.
* :mod:`~vicbench.benchmark.store` - the run directory's episode files.
* :mod:`~vicbench.benchmark.schema` - declared table schemas, validation on load.
* :mod:`~vicbench.benchmark.tables` - episodes/summary tables, markdown.
* :mod:`~vicbench.benchmark.figures` - Fig. 5/6-style episode plots, summary bars.
* :mod:`~vicbench.benchmark.report` - :func:`write_report` from saved files, the recorded package versions.
* :mod:`~vicbench.benchmark.environments` - env id resolution; :mod:`~vicbench.benchmark.progress`.
* :mod:`~vicbench.benchmark.backends` - where episodes execute: the serial loop and the local process pool
  (``LocalBackend``, over :mod:`~vicbench.worker_pool`), ``RayBackend``, ``make_backend``.
* :mod:`~vicbench.benchmark.run_folder` - guarding, locking, comparing and extending a run folder.
* :mod:`~vicbench.benchmark.sweep` - parameter sweeps: ``config`` (:func:`load_sweep`), ``plan`` (expansion),
  ``run`` (:func:`run_sweep`), ``report`` (grouped results).
"""

from __future__ import annotations

from vicbench.benchmark.report import Report, read_config, write_report
from vicbench.benchmark.runner import SuiteResult, check_suite, run_suite
from vicbench.benchmark.schema import EPISODE_COLUMNS, read_episodes_csv, read_summary_csv, read_windows_csv
from vicbench.benchmark.store import StoredEpisode, load_episode, stored_episodes
from vicbench.benchmark.suite import DEFAULT_ENV_IDS, PolicySpec, SuiteConfig, builtin_suites, load_suite
from vicbench.benchmark.sweep import load_sweep, run_sweep

__all__ = [
    "DEFAULT_ENV_IDS",
    "EPISODE_COLUMNS",
    "PolicySpec",
    "Report",
    "StoredEpisode",
    "SuiteConfig",
    "SuiteResult",
    "builtin_suites",
    "check_suite",
    "load_episode",
    "load_suite",
    "load_sweep",
    "read_config",
    "read_episodes_csv",
    "read_summary_csv",
    "read_windows_csv",
    "run_suite",
    "run_sweep",
    "stored_episodes",
    "write_report",
]
