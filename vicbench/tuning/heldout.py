"""The end of a tune: the tuned policy against the policy's own parameters on held-out seeds.

Both run, through the benchmark runner, on the held-out seeds (``HELDOUT_SEED_BASE + i``, never a training
seed) of the ``random`` and ``disturbed`` conditions with the tune's episode settings, and on the
``per-disturbance`` suite when this vicbench ships it (its own conditions and episode lengths, the tune's
``decision_every`` and the held-out seeds); without it a note says it was skipped. Folders:
``DIR/heldout/baseline`` (the policy's own parameters: for OS the paper's OS) and ``DIR/heldout/tuned-<digest>``
(and ``...-per-disturbance``), ordinary resumable run folders. The table goes to ``heldout.md`` in the study
folder and the numbers to ``heldout.json`` beside it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vicbench.benchmark.runner import run_suite
from vicbench.benchmark.schema import read_episodes_csv
from vicbench.benchmark.suite import DEFAULT_ENV_IDS, PolicySpec, SuiteConfig, builtin_suites, load_suite
from vicbench.io_atomic import atomic_write_text, to_jsonable
from vicbench.policies.registry import policy_label
from vicbench.tuning.config import TuneConfig
from vicbench.tuning.space import params_digest

__all__ = ["HELDOUT_CONDITIONS", "PER_DISTURBANCE_SUITE", "HeldoutComparison", "compare", "condition_stats"]

HELDOUT_CONDITIONS: tuple[str, ...] = ("random", "disturbed")
"""Conditions of the held-out comparison."""
PER_DISTURBANCE_SUITE: str = "per-disturbance"
"""The built-in suite added to the comparison when present."""
GAIN_GOAL: float = 10.0
"""Percent F_z RMSE reduction on held-out random programs the issue asks of the tuned policy."""


@dataclass
class HeldoutComparison:
    """The held-out numbers per condition (``rows``), the markdown table, and notes (e.g. a skipped suite)."""

    rows: list[dict[str, Any]]
    markdown: str
    notes: list[str] = field(default_factory=list)
    verdict: str = ""


def condition_stats(frame_rows: list[Mapping[str, Any]]) -> dict[str, dict[str, float]]:
    """Per condition: episodes, ok, mean ``force_rmse_z`` (finite, ok), stops, min ``tank_min``, ticks below eps."""
    out: dict[str, dict[str, float]] = {}
    for row in frame_rows:
        c = out.setdefault(
            str(row["condition"]),
            {
                "episodes": 0,
                "ok": 0,
                "rmse_sum": 0.0,
                "rmse_n": 0,
                "stops": 0,
                "tank_min": math.inf,
                "below": 0,
                "completed_sum": 0.0,
            },
        )
        c["episodes"] += 1
        if row.get("status") != "ok":
            continue
        c["ok"] += 1
        rmse = float(row["force_rmse_z"])
        if math.isfinite(rmse):
            c["rmse_sum"] += rmse
            c["rmse_n"] += 1
        c["stops"] += bool(row["safety_stop"])
        c["tank_min"] = min(c["tank_min"], float(row["tank_min"]))
        c["below"] += int(row["tank_below_eps_steps"])
        c["completed_sum"] += float(row["completed_fraction"])
    for c in out.values():
        c["force_rmse_z"] = c["rmse_sum"] / c["rmse_n"] if c["rmse_n"] else math.nan
        c["completed"] = c["completed_sum"] / c["ok"] if c["ok"] else math.nan
    return out


def _run(suite: SuiteConfig, run_dir: Path, workers: int, backend: Any) -> dict[str, dict[str, float]]:
    run_suite(suite, run_dir, workers=workers, progress=False, report=True, backend=backend)
    return condition_stats(read_episodes_csv(run_dir / "episodes.csv").to_dict(orient="records"))


def _fmt(x: float, spec: str = ".3g") -> str:
    return "-" if not math.isfinite(x) else format(x, spec)


def compare(
    config: TuneConfig,
    best_params: Mapping[str, Any],
    out: Path,
    *,
    workers: int = 1,
    backend: Any = None,
    log: Callable[[str], None] | None = None,
) -> HeldoutComparison:
    """Run and compare the policy's own parameters and ``best_params`` on the held-out seeds (module doc)."""
    note = log or (lambda _msg: None)
    label = policy_label(config.policy)
    base = PolicySpec(config.policy, dict(config.policy_params), label=label)
    tuned = PolicySpec(config.policy, dict(best_params), label=f"{label}-tuned")
    digest = params_digest(dict(best_params))
    conditions = tuple(c for c in HELDOUT_CONDITIONS if c in DEFAULT_ENV_IDS)
    groups: list[tuple[str, SuiteConfig, SuiteConfig]] = []

    def suite(spec: PolicySpec) -> SuiteConfig:
        return SuiteConfig(
            name="tune-heldout",
            description="vicbench tune: held-out comparison",
            policies=(spec,),
            conditions=conditions,
            seeds=config.heldout_seeds,
            env_kwargs=config.env_kwargs,
            workers=workers,
            figures=False,
        )

    groups.append(("", suite(base), suite(tuned)))
    notes: list[str] = []
    if PER_DISTURBANCE_SUITE in builtin_suites():
        pd_suite = load_suite(PER_DISTURBANCE_SUITE)
        kw = {**pd_suite.env_kwargs, "decision_every": config.decision_every}

        def pd(spec: PolicySpec) -> SuiteConfig:
            return pd_suite.replace(
                policies=(spec,), seeds=config.heldout_seeds, env_kwargs=kw, workers=workers, figures=False
            )

        groups.append(("-" + PER_DISTURBANCE_SUITE, pd(base), pd(tuned)))
    else:
        notes.append(
            f"the {PER_DISTURBANCE_SUITE!r} suite is not among this vicbench's built-in suites "
            f"({', '.join(builtin_suites())}); skipped it"
        )
        note(notes[-1])
    rows: list[dict[str, Any]] = []
    for suffix, s_base, s_tuned in groups:
        note(f"held-out episodes{suffix or ''}: {label} and {label}-tuned on seeds {list(config.heldout_seeds)}")
        a = _run(s_base, out / "heldout" / f"baseline{suffix}", workers, backend)
        b = _run(s_tuned, out / "heldout" / f"tuned-{digest}{suffix}", workers, backend)
        for cond in s_base.conditions:
            pa, pb = a.get(cond, {}), b.get(cond, {})
            ra, rb = pa.get("force_rmse_z", math.nan), pb.get("force_rmse_z", math.nan)
            gain = 100.0 * (ra - rb) / ra if ra and math.isfinite(ra) and math.isfinite(rb) else math.nan
            rows.append(
                {
                    "condition": cond,
                    "suite": suffix.lstrip("-") or "tune",
                    "episodes": int(pa.get("episodes", 0)),
                    "rmse_base": ra,
                    "rmse_tuned": rb,
                    "gain_pct": gain,
                    "stops_base": int(pa.get("stops", 0)),
                    "stops_tuned": int(pb.get("stops", 0)),
                    "failed_base": int(pa.get("episodes", 0) - pa.get("ok", 0)),
                    "failed_tuned": int(pb.get("episodes", 0) - pb.get("ok", 0)),
                    "tank_min_base": pa.get("tank_min", math.nan),
                    "tank_min_tuned": pb.get("tank_min", math.nan),
                    "below_eps_base": int(pa.get("below", 0)),
                    "below_eps_tuned": int(pb.get("below", 0)),
                    "completed_base": pa.get("completed", math.nan),
                    "completed_tuned": pb.get("completed", math.nan),
                }
            )
    head = (
        f"| condition | episodes | F_z RMSE {label} [N] | F_z RMSE {label}-tuned [N] | change | safety stops "
        f"{label} / tuned | tank min {label} / tuned [J] | ticks T < eps {label} / tuned | completed {label} / tuned |"
    )
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        name = r["condition"] if r["suite"] == "tune" else f"{r['suite']}: {r['condition']}"
        change = "-" if not math.isfinite(r["gain_pct"]) else f"{-r['gain_pct']:+.1f} %"
        lines.append(
            f"| {name} | {r['episodes']} | {_fmt(r['rmse_base'])} | {_fmt(r['rmse_tuned'])} | {change} | "
            f"{r['stops_base']} / {r['stops_tuned']} | {_fmt(r['tank_min_base'], '.4f')} / "
            f"{_fmt(r['tank_min_tuned'], '.4f')} | {r['below_eps_base']} / {r['below_eps_tuned']} | "
            f"{_fmt(r['completed_base'], '.2f')} / {_fmt(r['completed_tuned'], '.2f')} |"
        )
    verdict = _verdict(rows, label)
    markdown = (
        f"Held-out seeds {list(config.heldout_seeds)} (never a training seed); {label} = the policy's own "
        f"parameters, {label}-tuned = best_params.yaml. Change = F_z RMSE of the tuned policy relative to {label}.\n\n"
        + "\n".join(lines)
        + "\n\n"
        + "".join(f"Note: {n}.\n" for n in notes)
        + (verdict + "\n" if verdict else "")
    )
    atomic_write_text(out / "heldout.md", markdown)
    doc = {"rows": rows, "notes": notes, "verdict": verdict, "best_params": dict(best_params)}
    atomic_write_text(out / "heldout.json", json.dumps(to_jsonable(doc), indent=2, sort_keys=True) + "\n")
    return HeldoutComparison(rows, markdown, notes, verdict)


def _verdict(rows: list[dict[str, Any]], label: str) -> str:
    rnd = [r for r in rows if r["condition"] == "random" and r["suite"] == "tune"]
    if not rnd:
        return ""
    r = rnd[0]
    ok_gain = math.isfinite(r["gain_pct"]) and r["gain_pct"] >= GAIN_GOAL
    ok_stops = r["stops_tuned"] <= r["stops_base"] and r["failed_tuned"] == 0
    ok_tank = r["below_eps_tuned"] == 0
    met = ok_gain and ok_stops and ok_tank
    return (
        f"Held-out random programs: the tuned policy {'meets' if met else 'does not meet'} the goal "
        f"(>= {GAIN_GOAL:g} % lower F_z RMSE than {label}, no more safety stops, tank never below eps): "
        f"gain {_fmt(r['gain_pct'], '.1f')} %, stops {r['stops_base']} -> {r['stops_tuned']}, "
        f"ticks below eps {r['below_eps_tuned']}."
    )
