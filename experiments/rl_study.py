"""RL at scale (issue 22): learning curves over seeds, the hours to match LS and OS, and the benchmark table.

Reads the curve CSVs of ``experiments/rl_long_runs.py`` (``--curves-dir``,
files ``rl_curve_*.csv``, one per run: :data:`vicbench.rl.curves.CURVE_COLUMNS`),
runs LS, OS and HS on the same held-out seeds, conditions and episode length
as the runs' evaluations (cached in ``--curves-dir/rl_references.json``), and
writes:

* the figure (``--figure``): per condition, force RMSE z, success rate and
  safety stops against hours of simulated robot experience, the mean over
  seeds with a min-max band, LS and OS as dashed lines;
* the hours-to-match table: for each algorithm, the first evaluation at which
  its mean-over-seeds nominal F_z RMSE is at most LS's (OS's), or "not within
  N h" (N: the experience every seed of it reached);
* optionally (``--ablation``) the reward/observation ablation of
  ``experiments/rl_reward_ablation.py`` and (``--bench-model``) the benchmark:
  RL (that model), RL+shield, RL+shield-lower, OS, LS, HS on nominal, the
  paper's disturbed program and random programs, and the shield against the
  tank-draining adversary.

    python experiments/rl_study.py [--curves-dir experiments] [--report experiments/REPORT_rl.md] \\
        [--curve-plant NAME] [--ablation runs/ablation_nominal.json ...] \\
        [--bench-model runs/rl_long/ppo-s0/model.zip [--bench-residual-model MODEL] --bench-out DIR]

``--curve-plant`` names the simulation the runs were evaluated on; the references cache
(``rl_references.json``) records it, and a cache of another simulation is never used or overwritten.

Ends with one line ``RESULT {json}``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from vicbench.io_atomic import atomic_write_text
from vicbench.metrics import compute_metrics
from vicbench.policies import make_policy
from vicbench.rl import RL_CONDITIONS
from vicbench.rl.config import EVAL_SEED_BASE
from vicbench.rl.curves import first_reaching, read_curve, run_label

REFERENCES = ("OS", "LS", "HS")
METRICS = (("force_rmse_z", "force RMSE z [N]"), ("success_rate", "success rate"), ("safety_stops", "safety stops"))


def _reference(name: str, condition: str, seeds: list[int], env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``name`` on ``condition`` x ``seeds``: the curve's metrics (same definitions as an evaluation)."""
    rmse, success, stops, tank = [], [], 0, []
    env = gym.make(RL_CONDITIONS[condition], **env_kwargs)
    policy = make_policy(name, env)
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        policy.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, _ = env.step(policy.act(obs))
            if terminated or truncated:
                break
        m = compute_metrics(env.unwrapped.episode_record())
        if not math.isnan(float(m["force_rmse_z"])):
            rmse.append(float(m["force_rmse_z"]))
        success.append(bool(m["success"]))
        stops += bool(m["safety_stop"])
        tank.append(float(m["tank_min"]))
    env.close()
    return {
        "force_rmse_z": float(np.mean(rmse)) if rmse else math.nan,
        "success_rate": float(np.mean(success)),
        "safety_stops": stops,
        "tank_min": float(np.mean(tank)),
    }


def references(
    cache: Path, conditions: list[str], episodes: int, eval_seconds: float | None, plant: str = "current"
) -> dict[str, Any]:
    """LS, OS, HS per condition on the evaluation episodes (read from ``cache`` when its settings match).

    ``plant`` names the simulation the runs were evaluated on: ``"current"`` (this checkout: computed here when
    the cache does not match) or a name recorded in a cache computed elsewhere (e.g. by this function in a
    checkout of the commit the runs trained on); then the cache must hold it, so curves and references always
    come from the same simulation."""
    key = {"conditions": conditions, "episodes": episodes, "eval_seconds": eval_seconds, "decision_every": 20}
    key["plant"] = plant
    if cache.is_file():
        data = json.loads(cache.read_text(encoding="utf-8"))
        if data.get("key") == key:
            return data["refs"]
        held = data.get("key", {}).get("plant")
        if held is not None and held != plant:  # never overwrite references of another simulation
            raise SystemExit(
                f"rl_study: {cache} holds references for plant {held!r}, not {plant!r}: pass --curve-plant with that "
                "name if the curves come from it, or move the file"
            )
    if plant != "current":
        raise SystemExit(
            f"rl_study: no references for plant {plant!r} in {cache} (key {key}); compute them in a checkout of "
            "that plant with references() and store them under that key"
        )
    env_kwargs: dict[str, Any] = {"decision_every": 20}
    if eval_seconds is not None:
        env_kwargs["max_episode_seconds"] = eval_seconds
    seeds = [EVAL_SEED_BASE + i for i in range(episodes)]
    refs = {n: {c: _reference(n, c, seeds, env_kwargs) for c in conditions} for n in REFERENCES}
    atomic_write_text(cache, json.dumps({"key": key, "refs": refs}, indent=1))
    return refs


def _by_label(curves: list[list[dict[str, Any]]]) -> dict[str, dict[int, list[dict[str, Any]]]]:
    """label -> seed -> rows."""
    out: dict[str, dict[int, list[dict[str, Any]]]] = {}
    for rows in curves:
        if rows:
            out.setdefault(run_label(rows[0]["algo"], rows[0]["variant"]), {})[rows[0]["seed"]] = rows
    return out


def _series(seeds: dict[int, list[dict[str, Any]]], condition: str, key: str) -> tuple[list[float], np.ndarray]:
    """Hours and a (seeds x points) array of ``key`` at the evaluations every seed reached."""
    per_seed = {
        s: {r["decisions"]: r for r in rows if r["condition"] == condition} for s, rows in sorted(seeds.items())
    }
    common = sorted(set.intersection(*(set(d) for d in per_seed.values()))) if per_seed else []
    hours = [next(iter(per_seed.values()))[n]["hours"] for n in common]
    values = np.array([[float(d[n][key]) for n in common] for d in per_seed.values()], dtype=np.float64)
    return hours, values


def plot(labels: dict[str, dict[int, list[dict[str, Any]]]], refs: dict[str, Any], conditions: list[str], path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(METRICS), len(conditions), figsize=(4.2 * len(conditions), 3.0 * len(METRICS)))
    axes = np.atleast_2d(axes)
    colors = ("k", "tab:purple", "tab:orange", "tab:cyan")
    for j, condition in enumerate(conditions):
        for i, (key, label) in enumerate(METRICS):
            ax = axes[i, j]
            for (name, seeds), color in zip(labels.items(), colors, strict=False):
                hours, v = _series(seeds, condition, key)
                if not hours:
                    continue
                ax.plot(hours, np.nanmean(v, axis=0), "o-", ms=3, color=color, label=f"{name} ({len(seeds)} seeds)")
                ax.fill_between(hours, np.nanmin(v, axis=0), np.nanmax(v, axis=0), color=color, alpha=0.2)
            for ref, color in (("OS", "tab:green"), ("LS", "tab:blue")):
                ax.axhline(refs[ref][condition][key], color=color, ls="--", label=ref)
            ax.set_title(f"{condition}: {label}", fontsize=9)
            ax.set_xlabel("simulated robot experience [h]")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def hours_table(labels: dict[str, dict[int, list[dict[str, Any]]]], refs: dict[str, Any]) -> tuple[str, dict]:
    """The hours-to-match table (markdown) and its values."""
    lines = [
        "| algorithm | seeds | experience reached [h] | decisions | first h at LS's nominal F_z RMSE | "
        "first h at OS's | final nominal F_z RMSE [N] (mean, min-max over seeds) |",
        "|---|---|---|---|---|---|---|",
    ]
    values: dict[str, Any] = {}
    for name, seeds in labels.items():
        hours, v = _series(seeds, "nominal", "force_rmse_z")
        if not hours:
            continue
        mean = np.nanmean(v, axis=0)
        reached = hours[-1]
        decisions = min(max(r["decisions"] for r in rows) for rows in seeds.values())
        hit = {ref: first_reaching(hours, mean.tolist(), refs[ref]["nominal"]["force_rmse_z"]) for ref in ("LS", "OS")}
        cell = {ref: (f"{h:.3f}" if h is not None else f"not within {reached:.3f} h") for ref, h in hit.items()}
        lines.append(
            f"| {name} | {len(seeds)} | {reached:.3f} | {decisions} | {cell['LS']} | {cell['OS']} | "
            f"{mean[-1]:.2f} ({np.nanmin(v[:, -1]):.2f}-{np.nanmax(v[:, -1]):.2f}) |"
        )
        values[name] = {"hours_reached": reached, "hours_to_LS": hit["LS"], "hours_to_OS": hit["OS"]}
    return "\n".join(lines) + "\n", values


def final_table(labels: dict[str, dict[int, list[dict[str, Any]]]], refs: dict[str, Any], conditions: list[str]) -> str:
    """The last common evaluation of each algorithm per condition, with LS, OS, HS on the same episodes."""
    lines = [
        "| policy | condition | force RMSE z [N] | success rate | safety stops (per seed) | tank_min [J] |",
        "|---|---|---|---|---|---|",
    ]
    for condition in conditions:
        for name, seeds in labels.items():
            cells = []
            for key in ("force_rmse_z", "success_rate", "safety_stops", "tank_min"):
                _, v = _series(seeds, condition, key)
                last = v[:, -1] if v.size else np.array([math.nan])
                cells.append(f"{np.nanmean(last):.3g} ± {np.nanstd(last):.2g}")
            lines.append(f"| {name} | {condition} | " + " | ".join(cells) + " |")
        for ref in REFERENCES:
            r = refs[ref][condition]
            lines.append(
                f"| {ref} | {condition} | {r['force_rmse_z']:.3g} | {r['success_rate']:.3g} | {r['safety_stops']} | "
                f"{r['tank_min']:.4g} |"
            )
    return "\n".join(lines) + "\n"


def ablation_table(paths: list[Path]) -> str:
    """The rows of ``experiments/rl_reward_ablation.py`` results (JSON)."""
    lines = []
    for path in paths:
        data = json.loads(path.read_text(encoding="utf-8"))
        length = "full episodes" if data["seconds"] is None else f"first {data['seconds']:g} s"
        lines += [
            f"{data['condition']}, {length}, seed(s) {sorted({r['seed'] for r in data['rows']})}, weights "
            f"{data['weights']}:",
            "",
            "| policy | return | return, stop term <= 100 decisions | force | stiffness | tank | stop | "
            "F_z RMSE [N] | mean k_z [N/m] | ticks T < eps | safety stop |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in data["rows"]:
            lines.append(
                f"| {r['policy']} | {r['return']:.1f} | {r.get('return_stop_h100', math.nan):.1f} | "
                f"{r['r_force']:.1f} | {r['r_stiffness']:.1f} | {r['r_tank']:.1f} | {r['r_stop']:.1f} | "
                f"{r['force_rmse_z']:.2f} | {r['mean_k_z']:.0f} | {r['tank_below_eps_steps']} | {r['safety_stop']} |"
            )
        stats = data.get("obs_stats") or []
        faint = [s["entry"] for s in stats if s["std"] < 0.02]
        if stats:
            lines += [
                "",
                f"Scaled RL observation over the OS episode: entries with std < 0.02: {faint or 'none'}; the tank "
                f"entry (T / 5 J) spans {min(s['min'] for s in stats if s['entry'].startswith('tank')):.3f}-"
                f"{max(s['max'] for s in stats if s['entry'].startswith('tank')):.3f}, so the margin T - eps near "
                "eps = 0.4 J (the tank term's trigger) moves the entry by 2e-4 per mJ.",
            ]
        lines.append("")
    return "\n".join(lines) + "\n"


def _benchmark(
    model: Path, out: Path, seeds: int, workers: int, seconds: float | None, residual: Path | None = None
) -> str:
    from vicbench.benchmark import PolicySpec, load_suite, run_suite

    extra = (
        ()
        if residual is None
        else (
            PolicySpec("RL-residual", {"path": str(residual)}),
            PolicySpec("RL-residual+shield", {"path": str(residual)}),
        )
    )
    suite = load_suite("default").replace(
        name="rl",
        description=(
            "RL, RL+shield, RL+shield-lower, (RL-residual, RL-residual+shield,) OS, LS, HS on nominal, the "
            "paper's disturbed program and random programs."
        ),
        policies=(
            PolicySpec("RL", {"path": str(model)}),
            PolicySpec("RL+shield", {"path": str(model)}),
            PolicySpec("RL+shield-lower", {"path": str(model)}),
            *extra,
            PolicySpec("OS", {"solver": "exact"}),
            PolicySpec("LS"),
            PolicySpec("HS"),
        ),
        conditions=("nominal", "disturbed", "random"),
        seeds=seeds,
        workers=workers,
        figures=False,
        env_kwargs={} if seconds is None else {"max_episode_seconds": seconds},
    )
    result = run_suite(suite, out, progress=False)
    assert result.report is not None
    return result.report.markdown + "\n" + _passivity_table(out)


def _passivity_table(out: Path) -> str:
    """Passivity per policy and condition: ticks below eps, tank minimum, and what the shield changed."""
    import pandas as pd

    df = pd.read_csv(out / "episodes.csv")
    lines = [
        "Passivity (mean over seeds): ticks with T < eps, the tank's minimum, and for the shielded policy the "
        "share of decisions whose proposal it changed and the mean change per decision (N/m).",
        "",
        "| policy | condition | ticks T < eps | tank_min [J] | shield changed | mean change [N/m] |",
        "|---|---|---|---|---|---|",
    ]
    for (policy, condition), g in df.groupby(["policy", "condition"], sort=False):
        changed = g.get("stat_shield_changed_fraction")
        mean_change = g.get("stat_shield_mean_change")
        lines.append(
            f"| {policy} | {condition} | {g['tank_below_eps_steps'].mean():.0f} | {g['tank_min'].mean():.4f} | "
            + (
                f"{changed.mean():.1%} | {mean_change.mean():.1f} |"
                if changed is not None and changed.notna().any()
                else "- | - |"
            )
        )
    return "\n".join(lines) + "\n"


class TankDrainer:
    """The adversary: ``k = k_max`` on the axes where ``e_j xd_j < 0`` (stiffening drains the tank), else ``k_min``."""

    def __init__(self, env: Any) -> None:
        space = env.unwrapped.action_space
        self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: Any) -> np.ndarray:
        return np.where(obs["pos_error"] * obs["vel"] < 0.0, self.high, self.low)


def _adversary_table() -> str:
    """The tank-draining adversary with and without the shield, 1 and 20 ticks per decision, seed 0."""
    from vicbench.policies import shielded

    lines = [
        "The tank-draining adversary (`k = k_max` where `e_j xd_j < 0`, else `k_min`), seed 0, full episodes:",
        "",
        "| condition | ticks/decision | policy | ticks T < eps | tank_min [J] | safety stop | shield changed |",
        "|---|---|---|---|---|---|---|",
    ]
    for condition in ("nominal", "disturbed"):
        for every in (1, 20):
            for shield in (False, True):
                env = gym.make(RL_CONDITIONS[condition], decision_every=every)
                policy: Any = TankDrainer(env)
                if shield:
                    policy = shielded(policy, env)
                obs, _ = env.reset(seed=0)
                policy.reset(seed=0)
                while True:
                    obs, _, terminated, truncated, _ = env.step(policy.act(obs))
                    if terminated or truncated:
                        break
                m = compute_metrics(env.unwrapped.episode_record())
                changed = f"{policy.episode_stats()['shield_changed_fraction']:.1%}" if shield else "-"
                stop = f"at {m['stop_time']:.1f} s" if m["safety_stop"] else "no"
                lines.append(
                    f"| {condition} | {every} | {'adversary+shield' if shield else 'adversary'} | "
                    f"{m['tank_below_eps_steps']} | {m['tank_min']:.4f} | {stop} | {changed} |"
                )
                env.close()
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    here = Path(__file__).resolve().parent
    ap.add_argument("--curves-dir", type=Path, default=here, help="where the rl_curve_*.csv files are")
    ap.add_argument("--eval-seconds", type=float, help="the runs' --eval-seconds (default: full episodes)")
    ap.add_argument("--figure", type=Path, default=here / "rl_curves.png")
    ap.add_argument("--report", type=Path, default=here / "REPORT_rl.md")
    ap.add_argument("--ablation", type=Path, nargs="*", default=[], help="rl_reward_ablation.py --out files")
    ap.add_argument("--bench-model", type=Path, help="also benchmark this vicbench train model as RL")
    ap.add_argument("--bench-residual-model", type=Path, help="and this residual model as RL-residual")
    ap.add_argument(
        "--curve-plant",
        default="current",
        help="the simulation the runs were evaluated on (default: this checkout); another name must be in the "
        "references cache, computed on that simulation",
    )
    ap.add_argument("--bench-out", type=Path, default=Path("runs/rl_bench"))
    ap.add_argument("--bench-seeds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--bench-seconds", type=float, help="cap the benchmark's episodes (quick checks only)")
    args = ap.parse_args()
    if args.bench_residual_model is not None and args.bench_model is None:
        ap.error("--bench-residual-model needs --bench-model")

    paths = sorted(args.curves_dir.glob("rl_curve_*.csv"))
    curves = [read_curve(p) for p in paths]
    labels = _by_label(curves)
    rows = [r for c in curves for r in c]
    conditions = [c for c in ("nominal", "disturbed", "random") if any(r["condition"] == c for r in rows)]
    episodes = min((r["episodes"] for r in rows), default=0)
    sections = ["## RL at scale (issue 22)", "", "Generated by `python experiments/rl_study.py` (see its docstring)."]
    result: dict[str, Any] = {"curves": [str(p) for p in paths]}
    if rows:
        refs = references(
            args.curves_dir / "rl_references.json", conditions, episodes, args.eval_seconds, args.curve_plant
        )
        plot(labels, refs, conditions, args.figure)
        table, hours = hours_table(labels, refs)
        length = "full episodes" if args.eval_seconds is None else f"episodes capped at {args.eval_seconds:g} s"
        sections += [
            "",
            "### Learning curves",
            "",
            f"{len(paths)} runs (`experiments/rl_long_runs.py`; curves `rl_curve_*.csv`), evaluated on {episodes} "
            f"held-out seeds x {conditions}, {length}, 20 ticks per decision; LS, OS and HS on the same episodes"
            + ("" if args.curve_plant == "current" else f" and the same simulation ({args.curve_plant})")
            + ". "
            f"Figure: [`{args.figure.name}`]({args.figure.name}) (mean over seeds, band min-max).",
            "",
            "Hours of simulated robot experience at which the mean-over-seeds nominal F_z RMSE first reaches "
            f"LS's ({refs['LS']['nominal']['force_rmse_z']:.2f} N) and OS's "
            f"({refs['OS']['nominal']['force_rmse_z']:.2f} N):",
            "",
            table,
            "Last evaluation every seed reached (mean ± std over seeds; stops per seed's episodes):",
            "",
            final_table(labels, refs, conditions),
        ]
        result |= {"hours_to_match": hours, "references": refs}
    if args.ablation:
        sections += ["### Reward and observation ablation", "", ablation_table(args.ablation)]
    if args.bench_model is not None:
        table = _benchmark(
            args.bench_model, args.bench_out, args.bench_seeds, args.workers, args.bench_seconds,
            args.bench_residual_model,
        )  # fmt: skip
        sections += [
            "### The shield against the tank-draining adversary",
            "",
            _adversary_table(),
            "### RL, RL+shield, RL+shield-lower"
            + ("" if args.bench_residual_model is None else ", RL-residual, RL-residual+shield")
            + ", OS, LS, HS",
            "",
            f"Model `{args.bench_model}`"
            + ("" if args.bench_residual_model is None else f", residual model `{args.bench_residual_model}`")
            + "; this checkout's simulation; `vicbench run`'s default settings (1 kHz decisions; RL holds its action "
            f"for its training decision period), seeds 0..{args.bench_seeds - 1}.",
            "",
            table,
        ]
    atomic_write_text(args.report, "\n".join(sections) + "\n")
    print("RESULT " + json.dumps(result, default=float))


if __name__ == "__main__":
    main()
