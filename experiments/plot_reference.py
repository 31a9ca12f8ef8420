"""Draw the demonstrations and the learned GMR reference (mean +- 2 sigma), per axis.

Position (left column) and force (right column) along x, y, z against the
model's time axis, the demonstrations resampled onto it the way the fit saw
them (same alignment), as in the paper's profile figures. PNG, Agg backend.

Usage::

    python experiments/plot_reference.py --demos DEMOS_DIR --model MODEL.npz --out reference.png
    python experiments/plot_reference.py --synthetic --out reference.png     # no simulator needed

With ``--synthetic``, synthetic cleaning demonstrations are generated
(and written to ``--demos`` if given); the model is loaded from ``--model``
if that file exists, otherwise fitted (and written to ``--model`` if given).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from vicbench.learning import (
    GMR,
    Demonstration,
    GMMFitConfig,
    GMMModel,
    SyntheticCleaningTask,
    align_demos,
    fit_reference,
    load_demo_set,
    load_model,
    save_demo_set,
    save_model,
    synthetic_cleaning_demos,
)

_AXES = ("x", "y", "z")


def plot_reference(demos: Sequence[Demonstration], model: GMMModel, out: Path, *, title: str = "") -> Path:
    """Write the figure for ``demos`` and ``model`` to ``out`` (PNG); return ``out``."""
    method = model.metadata.get("alignment", {}).get("method", "linear")
    aligned = align_demos(demos, method=method, rate_hz=100.0)
    t_start, t_end = model.time_range
    times = np.linspace(t_start, t_end, max(int((t_end - t_start) * 100.0), 2))
    result = GMR(model)(times)
    assert result.covariance is not None
    std = np.sqrt(np.diagonal(result.covariance, axis1=1, axis2=2))

    fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex=True)
    columns = (
        ("position", "m", aligned.x_d, result.x_d, std[:, 0:3]),
        ("force", "N", aligned.f_ext_hat, result.f_d, std[:, 6:9]),
    )
    for col, (label, unit, demo_values, mean, sigma) in enumerate(columns):
        for row, axis in enumerate(_AXES):
            ax = axes[row, col]
            for i in range(aligned.n_demos):
                ax.plot(
                    aligned.t, demo_values[i, :, row], color="0.55", lw=0.7, label="demonstrations" if i == 0 else None
                )
            ax.fill_between(
                times,
                mean[:, row] - 2 * sigma[:, row],
                mean[:, row] + 2 * sigma[:, row],
                color="tab:blue",
                alpha=0.25,
                label="GMR $\\pm 2\\sigma$",
            )
            ax.plot(times, mean[:, row], color="tab:blue", lw=1.5, label="GMR mean")
            ax.set_ylabel(f"{label} {axis} [{unit}]")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel(f"time [s] (demonstrations aligned: {method})")
    axes[0, 0].legend(loc="best", fontsize=8)
    fit = model.metadata.get("fit", {})
    fig.suptitle(
        title
        or f"GMR reference, K = {model.n_components}, {len(demos)} demonstrations, BIC over K = "
        f"{fit.get('ks', ['?'])[0]}..{fit.get('ks', ['?'])[-1]}"
    )
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--demos", type=Path, help="directory of demo_XXX.npz files")
    parser.add_argument("--model", type=Path, help="model .npz written by `vicbench learn`")
    parser.add_argument("--out", type=Path, default=Path("reference.png"), help="output PNG (default: %(default)s)")
    parser.add_argument("--synthetic", action="store_true", help="generate synthetic demonstrations instead of loading")
    parser.add_argument("--n-strokes", type=int, default=6, help="strokes of the synthetic task (default: %(default)s)")
    parser.add_argument(
        "--seed", type=int, default=0, help="seed of the synthetic demonstrations (default: %(default)s)"
    )
    args = parser.parse_args(argv)

    if args.synthetic:
        demos = synthetic_cleaning_demos(3, task=SyntheticCleaningTask(n_strokes=args.n_strokes), seed=args.seed)
        if args.demos is not None:
            save_demo_set(args.demos, demos, overwrite=True)
    elif args.demos is None or args.model is None:
        parser.error("--demos and --model are required unless --synthetic is given")
    else:
        demos = load_demo_set(args.demos)

    if args.model is not None and args.model.is_file():
        model = load_model(args.model)
    elif args.synthetic:
        start = time.perf_counter()
        result = fit_reference(demos, GMMFitConfig())
        print(f"fitted K = {result.report.chosen_k} in {time.perf_counter() - start:.1f} s", file=sys.stderr)
        model = result.model
        if args.model is not None:
            save_model(model, args.model)
    else:
        parser.error(f"--model: {args.model} not found")
    print(plot_reference(demos, model, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
