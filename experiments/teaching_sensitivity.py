"""How much the learned reference moves when the inputs of the fit move by floating-point noise.

``vicbench teach`` + ``vicbench learn`` cannot be bit for bit the same on every CPU: BLAS kernels,
their thread counts and SIMD paths sum in different orders, so the demonstrations and the fit differ
in the last bits. This script measures what such last-bit differences do to what the environments use,
the reference ``x_d, xd_d, F_d`` (and the F_d standard deviation) on the 1 kHz grid and its phase
windows, so that ``tests/test_teaching.py`` can bound the regenerated reference by a measured
sensitivity instead of an arbitrary tolerance on the GMM's parameters:

* **demo noise**: every recorded signal of every demonstration (not its clock ``t``) multiplied by
  ``1 + 1e-12 u`` (u standard normal, seeded), then the usual ``learn`` (alignment, fit), ``--draws`` times;
* **threads**: the same demonstrations fitted with BLAS pinned to 2 threads instead of 1
  (``GMMFitConfig.n_threads``);
* **shipped**: the fresh fit against the shipped model (``vicbench/data/reference_default.npz``).

Usage::

    python experiments/teaching_sensitivity.py --out runs/teaching_sensitivity [--demos DIR] [--draws 4] \
        [--rel 1e-12 1e-9] [--search]

Writes ``sensitivity.json`` into ``--out`` and ends with a ``RESULT {json}`` line. Numbers are the
largest absolute differences over the grid, per quantity (m, m/s, N, N, s).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from vicbench.envs.reference import default_reference_path, phase_windows
from vicbench.learning import GMMFitConfig, ReferenceTrajectory, load_model
from vicbench.learning.demo_set import demo_paths
from vicbench.learning.demonstration import Demonstration, load_demo
from vicbench.learning.gmm_model import GMMModel
from vicbench.learning.learn import fit_reference

CONTACT_THRESHOLD = 3.0  # N, TableCleaningParams.contact_threshold
QUANTITIES = ("x_d", "xd_d", "f_d", "f_std", "windows")
UNITS = {"x_d": "m", "xd_d": "m/s", "f_d": "N", "f_std": "N", "windows": "s"}


def reference_of(model: GMMModel) -> dict[str, np.ndarray]:
    """What the environment uses of a model: the 1 kHz reference from t = 0, its F_d std and phase windows."""
    traj = ReferenceTrajectory.from_model(model, rate_hz=1000.0, t_start=0.0)
    windows = phase_windows(traj.times, traj.f_d[:, 2], CONTACT_THRESHOLD)
    return {
        "x_d": traj.x_d,
        "xd_d": traj.xd_d,
        "f_d": traj.f_d,
        "f_std": traj.std[:, 6:9],
        "windows": np.asarray(windows, dtype=np.float64).ravel(),
    }


def difference(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, float]:
    """Largest absolute difference per quantity on the common part of the grid (inf if the windows differ in number)."""
    out: dict[str, float] = {}
    for q in QUANTITIES:
        if q == "windows" and a[q].shape != b[q].shape:
            out[q] = float("inf")
            continue
        n = min(len(a[q]), len(b[q]))
        out[q] = float(np.max(np.abs(a[q][:n] - b[q][:n])))
    out["grid_samples_differ_by"] = float(abs(len(a["x_d"]) - len(b["x_d"])))
    return out


def perturbed(demo: Demonstration, rng: np.random.Generator, rel: float) -> Demonstration:
    """``demo`` with every float signal but the clock ``t`` multiplied by ``1 + rel u``, u standard normal."""
    changes = {}
    for f in dataclasses.fields(demo):
        value = getattr(demo, f.name)
        if f.name != "t" and isinstance(value, np.ndarray) and value.dtype.kind == "f":
            changes[f.name] = value * (1.0 + rel * rng.standard_normal(value.shape))
    return dataclasses.replace(demo, **changes)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--demos", type=Path, help="demonstrations to use (default: run `teach` with seeds 0-2)")
    parser.add_argument("--draws", type=int, default=4, help="demo-noise draws")
    parser.add_argument("--rel", type=float, nargs="+", default=[1e-12], help="relative sizes of the demo noise")
    parser.add_argument(
        "--search",
        action="store_true",
        help="refit with the K search for every row (default: the noise rows keep the baseline's K, which the"
        " search picks again unless the BIC ranking of two K flips; that is ~30x cheaper)",
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    demos_dir = args.demos
    if demos_dir is None:
        from vicbench.teaching import teach

        demos_dir = args.out / "demos"
        teach(demos_dir, 3, 0, overwrite=True)
    demos = [load_demo(p) for p in demo_paths(demos_dir)]

    def report(name: str, row: dict[str, float]) -> None:
        rows[name] = row
        print(f"{name:24s} " + "  ".join(f"{q} {row[q]:.3g}" for q in QUANTITIES), flush=True)

    rows: dict[str, dict[str, float]] = {}
    base_model = fit_reference(demos).model
    base = reference_of(base_model)
    shipped_model = load_model(default_reference_path())
    row = difference(base, reference_of(shipped_model))
    row["means_rel"] = float(
        np.max(np.abs(base_model.means - shipped_model.means) / np.maximum(np.abs(shipped_model.means), 1e-12))
    )
    row["k_equal"] = float(base_model.n_components == shipped_model.n_components)
    report("shipped", row)
    fixed = GMMFitConfig() if args.search else GMMFitConfig(n_components=base_model.n_components)
    for rel in args.rel:
        for i in range(args.draws):
            rng = np.random.default_rng(i)
            model = fit_reference([perturbed(d, rng, rel) for d in demos], fixed).model
            row = difference(base, reference_of(model))
            row["k_equal"] = float(model.n_components == base_model.n_components)
            report(f"demo_noise_{rel:g}_{i}", row)
    threads = dataclasses.replace(fixed, n_threads=2)
    report("threads_2", difference(base, reference_of(fit_reference(demos, threads).model)))

    noise = [r for name, r in rows.items() if name.startswith("demo_noise") or name.startswith("threads")]
    largest = {q: max(r[q] for r in noise) for q in QUANTITIES}
    result = {
        "rel": args.rel,
        "k_search_for_noise_rows": bool(args.search),
        "k": base_model.n_components,
        "draws": args.draws,
        "units": UNITS,
        "rows": rows,
        "largest_under_noise": largest,
        "shipped_vs_fresh": {q: rows["shipped"][q] for q in QUANTITIES},
        "wall_s": time.perf_counter() - start,
    }
    (args.out / "sensitivity.json").write_text(json.dumps(result, indent=2) + "\n")
    print("RESULT " + json.dumps({"largest_under_noise": largest, "shipped_vs_fresh": result["shipped_vs_fresh"]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
