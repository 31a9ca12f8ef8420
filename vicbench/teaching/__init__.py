"""Kinesthetic teaching: the admittance interface, a simulated human teacher, recording sessions."""

from __future__ import annotations

import argparse

from vicbench.teaching.admittance import ADMITTANCE_LEVELS, AdmittanceGains, AdmittanceInterface, InterfaceButtons
from vicbench.teaching.session import TeachingConfig, record_demonstration, start_configuration, teach
from vicbench.teaching.teacher import SimulatedTeacher, TeacherParams


def teach_cli(argv: list[str]) -> int:
    """``vicbench teach --out DEMOS_DIR [--demos 3] [--seed S] [--overwrite]`` with a progress bar."""
    from tqdm import tqdm

    parser = argparse.ArgumentParser(
        prog="vicbench teach", description="Record demonstrations of the cleaning task with the simulated teacher."
    )
    parser.add_argument("--out", required=True, help="folder for demo_000.npz/.json, ...")
    parser.add_argument("--demos", type=int, default=3, help="number of demonstrations (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first demonstration (default 0)")
    parser.add_argument("--overwrite", action="store_true", help="replace existing demonstrations in --out")
    args = parser.parse_args(argv)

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
