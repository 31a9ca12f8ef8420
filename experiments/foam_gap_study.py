"""How closely the table's normal force follows the foam law over whole benchmark episodes.

For each variant of the scene's parameters (``--variant NAME:key=value,...``; by default the shipped
contact, ``face``, and its ablation ``scene.sponge.contact=corners``), pad thickness, policy (LS, HS, OS), program
(``nominal``; ``disturbed``, the paper's six disturbances randomised per seed; ``human``, its two human stops
alone, which ``disturbed`` never reaches as every policy safety-stops at disturbance 4) and seed, one full-length
episode (safety stop on, as the benchmark runs it). For each it reports the metrics ``foam_law_gap`` (the largest
``|F_z - foam_force|`` over the contact ticks without ``pad_limit``), ``landing_gap`` (the same over the ticks the
pad lands on: in contact after a tick without), the number of those ticks more than 5 N
off, ``pad_limit_ticks``, the F_z RMSE, the peak force and whether the safety stop fired. The variants are
ablations: one parameter of the layer changed at a time, to find what makes the table force leave the law.

    nice -n 5 python experiments/foam_gap_study.py [--variant NAME:key=value,...]... [--thicknesses 20,30]
        [--seeds 0,1] [--policies LS,HS,OS] [--programs nominal,disturbed,human] [--workers 2]
        [--out experiments/foam_gap]

Each episode runs as the benchmark runs it (:func:`vicbench.benchmark.episode.run_episode`; OS with the
exact solver). Writes ``gap.csv`` and ``gap.md`` into ``--out`` and ends with ``RESULT {json}`` (per variant the worst
gap, the share of contact ticks off by more than 5 N, and the mean F_z RMSE and stops per policy).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

POLICIES = ("LS", "HS", "OS")
DEFAULT_VARIANTS = ("face:", "corners:scene.sponge.contact=corners")
PROGRAMS = ("nominal", "disturbed", "human")
HUMAN = ("5_human_stop_stroke", "6_human_stop_free")  # the disturbances "disturbed" never reaches (stop at 4)
TOLERANCE = 5.0  # N


def frame_markdown(df: pd.DataFrame) -> str:
    """A plain Markdown table of ``df`` (floats to 2 decimals)."""
    cells = [[f"{v:.2f}" if isinstance(v, float) else str(v) for v in row] for row in df.itertuples(index=False)]
    lines = ["| " + " | ".join(map(str, df.columns)) + " |", "|" + "|".join("---" for _ in df.columns) + "|"]
    return "\n".join(lines + ["| " + " | ".join(c) + " |" for c in cells])


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Per variant x policy x program: worst gap, ticks off, pad-limit ticks, mean RMSE and peak, stops."""
    return (
        df.groupby(["variant", "policy", "program"])
        .agg(
            worst_gap=("foam_law_gap", "max"),
            landing_gap=("landing_gap", "max"),
            ticks_off=("ticks_off", "sum"),
            contact_ticks=("contact_ticks", "sum"),
            pad_limit_ticks=("pad_limit_ticks", "sum"),
            force_rmse_z=("force_rmse_z", "mean"),
            peak_force=("peak_force", "mean"),
            stops=("safety_stop", "sum"),
            episodes=("seed", "count"),
        )
        .reset_index()
    )


def parse_variant(text: str) -> tuple[str, dict[str, float | str | bool]]:
    """``NAME:key=value,key=value`` (dotted parameter keys; true/false, numbers, else strings) -> (name, params)."""
    name, _, body = text.partition(":")
    params: dict[str, float | str | bool] = {}
    for item in filter(None, body.split(",")):
        key, _, value = item.partition("=")
        word = value.strip()
        if word in ("true", "false", "True", "False"):
            params[key.strip()] = word.lower() == "true"
            continue
        try:
            params[key.strip()] = float(word)
        except ValueError:
            params[key.strip()] = word
    return name, params


def episode(job: tuple[str, dict[str, float | str], int, str, str, int]) -> dict[str, object]:
    import vicbench
    from vicbench.benchmark import PolicySpec
    from vicbench.benchmark.episode import run_episode
    from vicbench.benchmark.episode_task import EpisodeTask

    variant, extra, mm, label, program, seed = job
    params: dict[str, object] = {**extra, "scene.sponge.thickness": mm / 1000}
    kwargs: dict[str, object] = {"params": params}
    if program != "nominal":
        params["randomize_disturbances"] = True
    if program == "human":
        kwargs["disturbances"] = list(HUMAN)
    env_id = vicbench.ENV_IDS["nominal" if program == "nominal" else "disturbed"]
    policy = PolicySpec(label, {"solver": "exact"} if label == "OS" else {})
    outcome = run_episode(EpisodeTask(policy, program, env_id, kwargs, seed))
    rec = outcome.record
    if rec is None:
        raise RuntimeError(f"{job}: {outcome.row.get('error')}")
    m = outcome.row
    contact = rec.in_contact & ~rec.pad_limit
    gap = np.abs(rec.force_true[:, 2] - rec.foam_force)[contact]
    landed = np.zeros_like(contact)
    landed[1:] = rec.in_contact[1:] & ~rec.in_contact[:-1]  # the ticks the pad lands on (contact after none)
    landings = np.abs(rec.force_true[:, 2] - rec.foam_force)[landed & contact]
    return {
        "variant": variant,
        "pad_mm": mm,
        "policy": label,
        "program": program,
        "seed": seed,
        "foam_law_gap": float(m["foam_law_gap"]),
        "ticks_off": int(np.count_nonzero(gap > TOLERANCE)),
        "landing_gap": float(landings.max()) if landings.size else float("nan"),
        "contact_ticks": int(contact.sum()),
        "pad_limit_ticks": int(m["pad_limit_ticks"]),
        "force_rmse_z": float(m["force_rmse_z"]),
        "peak_force": float(m["peak_force"]),
        "safety_stop": bool(m["safety_stop"]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--variant",
        action="append",
        default=None,
        help="NAME:key=value,... (repeatable); default: dr1 and dr3, contact_dampratio 1 and 3",
    )
    ap.add_argument("--thicknesses", default="20,30", help="pad thicknesses, mm")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--policies", default=",".join(POLICIES))
    ap.add_argument("--programs", default=",".join(PROGRAMS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "foam_gap")
    a = ap.parse_args()
    variants = [parse_variant(v) for v in (a.variant or DEFAULT_VARIANTS)]
    jobs = [
        (name, params, int(mm), label, program, int(s))
        for name, params in variants
        for mm in a.thicknesses.split(",")
        for label in a.policies.split(",")
        for program in a.programs.split(",")
        for s in a.seeds.split(",")
    ]
    print(f"{len(jobs)} episodes on {a.workers} workers; load average {os.getloadavg()}", flush=True)
    t0 = time.perf_counter()
    rows = []
    with mp.get_context("spawn").Pool(a.workers) as pool:
        for i, row in enumerate(pool.imap_unordered(episode, jobs), 1):
            rows.append(row)
            print(f"[{i}/{len(jobs)}] {row}", flush=True)
    df = pd.DataFrame(rows).sort_values(["variant", "pad_mm", "policy", "program", "seed"])
    a.out.mkdir(parents=True, exist_ok=True)
    df.to_csv(a.out / "gap.csv", index=False)
    variant_args = " ".join(f"--variant {v}" for v in (a.variant or DEFAULT_VARIANTS))
    md = frame_markdown(summarise(df))
    (a.out / "gap.md").write_text(
        f"Generated by `python experiments/foam_gap_study.py {variant_args} --thicknesses "
        f"{a.thicknesses} --seeds {a.seeds} --policies {a.policies} --programs {a.programs}`; "
        f"pads {a.thicknesses} mm pooled.\n\n{md}\n"
    )
    print(md)
    result: dict[str, object] = {"elapsed_s": round(time.perf_counter() - t0, 1)}
    for dr, g in df.groupby("variant"):
        result[f"{dr}_worst_gap"] = round(float(g["foam_law_gap"].max()), 2)
        result[f"{dr}_share_off"] = float(g["ticks_off"].sum() / max(int(g["contact_ticks"].sum()), 1))
        for label, gp in g.groupby("policy"):
            result[f"{dr}_{label}_rmse_z"] = round(float(gp["force_rmse_z"].mean()), 3)
            result[f"{dr}_{label}_stops"] = int(gp["safety_stop"].sum())
    print("RESULT " + json.dumps(result))


if __name__ == "__main__":
    main()
