"""Parameter sweeps: grids and seeded random draws over policy, env and disturbance parameters.

A sweep file varies a suite's parameters; running it runs the compiled suite through the ordinary
runner into one run folder and adds a summary grouped by the swept values.

* :mod:`~vicbench.benchmark.sweep.config` - :class:`SweepConfig`, :func:`load_sweep` (YAML, validated on load).
* :mod:`~vicbench.benchmark.sweep.plan` - :func:`expand_sweep`: variants, the compiled suite, episode keys.
* :mod:`~vicbench.benchmark.sweep.run` - :func:`run_sweep`: resumable, refuses to mix sweeps, ``extend``.
* :mod:`~vicbench.benchmark.sweep.report` - :func:`write_sweep_report`: grouped summary and figure.
"""

from __future__ import annotations

from vicbench.benchmark.sweep.config import SweepConfig, load_sweep
from vicbench.benchmark.sweep.plan import SweepPlan, expand_sweep
from vicbench.benchmark.sweep.report import SweepReport, write_sweep_report
from vicbench.benchmark.sweep.run import SweepRun, read_sweep_file, run_sweep

__all__ = [
    "SweepConfig",
    "SweepPlan",
    "SweepReport",
    "SweepRun",
    "expand_sweep",
    "load_sweep",
    "read_sweep_file",
    "run_sweep",
    "write_sweep_report",
]
