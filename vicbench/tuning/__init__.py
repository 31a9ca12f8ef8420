"""``vicbench tune``: Optuna TPE over a policy's declared parameters on training seeds, judged on held-out ones.

Usage::

    from vicbench.tuning import TuneConfig, run_tune

    result = run_tune(TuneConfig(policy="OS", condition="random", seeds=4), "runs/tune_os", trials=12)
    print(result.best_params)      # the mapping in runs/tune_os/best_params.yaml

Modules:

* :mod:`~vicbench.tuning.space` - the declared parameters (:class:`~vicbench.policies.protocol.TunableParameter`),
  the searched subset, :func:`compose_params`.
* :mod:`~vicbench.tuning.objective` - the objectives (``--objective``) and their penalties.
* :mod:`~vicbench.tuning.config` - :class:`TuneConfig`, the training and held-out seeds.
* :mod:`~vicbench.tuning.study` - :func:`run_tune`: the study folder, resume, outputs.
* :mod:`~vicbench.tuning.heldout` - the final comparison on held-out seeds.
* :mod:`~vicbench.tuning.command` - the ``vicbench tune`` subcommand.

See docs/tuning.md.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY: dict[str, str] = {  # imported on first use: `vicbench --help` builds the tune parser without them
    "HELDOUT_SEED_BASE": "vicbench.tuning.config",
    "TRAIN_SEED_BASE": "vicbench.tuning.config",
    "TuneConfig": "vicbench.tuning.config",
    "OBJECTIVES": "vicbench.tuning.objective",
    "compose_params": "vicbench.tuning.space",
    "declared_parameters": "vicbench.tuning.space",
    "search_space": "vicbench.tuning.space",
    "TunableParameter": "vicbench.policies.protocol",
    "TuneResult": "vicbench.tuning.study",
    "run_tune": "vicbench.tuning.study",
}

__all__ = [
    "HELDOUT_SEED_BASE",
    "OBJECTIVES",
    "TRAIN_SEED_BASE",
    "TunableParameter",
    "TuneConfig",
    "TuneResult",
    "compose_params",
    "declared_parameters",
    "run_tune",
    "search_space",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'vicbench.tuning' has no attribute {name!r}")
