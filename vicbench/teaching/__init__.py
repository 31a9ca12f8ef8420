"""Kinesthetic teaching: the admittance interface, a simulated human teacher, recording sessions."""

from __future__ import annotations

import argparse

from vicbench.teaching.admittance import ADMITTANCE_LEVELS, AdmittanceGains, AdmittanceInterface, InterfaceButtons
from vicbench.teaching.session import TeachingConfig, record_demonstration, start_configuration, teach
from vicbench.teaching.teacher import SimulatedTeacher, TeacherParams


def teach_cli(args: argparse.Namespace) -> int:
    """``vicbench teach --out DEMOS_DIR [--demos 3] [--seed S] [--overwrite]`` with a progress bar."""
    from tqdm import tqdm

    bar = tqdm(total=0, unit="tick", unit_scale=True, desc="teaching", dynamic_ncols=True)
    state = {"demo": -1}

    def progress(k: int, n_demos: int, i: int, n: int) -> None:
        if k != state["demo"]:
            state["demo"] = k
            bar.reset(total=n)
            bar.set_description(f"demonstration {k + 1}/{n_demos}")
        bar.n = i
        bar.refresh()

    try:
        paths = teach(args.out, args.demos, args.seed, progress=progress, overwrite=getattr(args, "overwrite", False))
    finally:
        bar.close()
    for p in paths:
        print(p)
    return 0


__all__ = [
    "ADMITTANCE_LEVELS",
    "AdmittanceGains",
    "AdmittanceInterface",
    "InterfaceButtons",
    "SimulatedTeacher",
    "TeacherParams",
    "TeachingConfig",
    "record_demonstration",
    "start_configuration",
    "teach",
    "teach_cli",
]
