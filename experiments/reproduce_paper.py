"""Regenerate the paper's nominal and disturbed experiments and judge each of its findings.

Runs (resumably, into ``--run-dir``) the default suite (LS, HS, OS x nominal,
disturbed x 3 seeds) and a "human" condition with only disturbances 5 and 6
(the paper's Fig. 6 (c2) shows them for HS separately, because HS stops at the
first table lift). Then, for each finding of docs/design.md sec. 9, computes the
numbers that decide it from the saved episode records and writes
``experiments/REPORT.md`` (and figures into the run directory). Nothing is
tuned here: the simulation's defaults are what the library ships.

    python experiments/reproduce_paper.py [--run-dir runs/paper] [--seeds 3] [--workers 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import vicbench
from vicbench.benchmark import PolicySpec, load_suite, run_suite, stored_episodes
from vicbench.envs.disturbances import paper_disturbances
from vicbench.episode_record import EpisodeRecord
from vicbench.io_atomic import atomic_write_text
from vicbench.metrics import contact_mask

HERE = Path(__file__).resolve().parent


def foam_law_lines(run_dirs: list[Path]) -> list[str]:
    """The REPORT's account of the foam law against the table over every episode of ``run_dirs``: the worst
    ``foam_law_gap`` (table force vs the law on contact ticks without ``pad_limit``) and the ``pad_limit`` ticks."""
    rows = [(d.name, ep.row) for d in run_dirs for ep in stored_episodes(d)]
    rows = [(name, row) for name, row in rows if np.isfinite(float(row.get("foam_law_gap", np.nan)))]
    if not rows:
        return []
    name, worst = max(rows, key=lambda r: float(r[1]["foam_law_gap"]))
    limits: dict[str, int] = {}
    for _, row in rows:
        limits[str(row["policy"])] = limits.get(str(row["policy"]), 0) + int(row["pad_limit_ticks"])
    return [
        "## The foam law on the benchmark's episodes",
        "",
        f"Over the {len(rows)} episodes above (`{'`, `'.join(str(d) for d in run_dirs)}`), the table's normal force "
        "against the foam law on every contact tick where no limit of the pad's layer carried force "
        f"(`foam_law_gap`, `docs/contact.md`): worst {float(worst['foam_law_gap']):.2f} N ({worst['policy']}, "
        f"{worst['condition']}, seed {worst['seed']}, in `{name}`); ticks with `pad_limit` per policy: "
        + ", ".join(f"{p} {n}" for p, n in sorted(limits.items()))
        + ".",
    ]


def _records(run_dir: Path) -> dict[tuple[str, str], list[EpisodeRecord]]:
    out: dict[tuple[str, str], list[EpisodeRecord]] = {}
    for ep in stored_episodes(run_dir):
        record = ep.load_record()
        if record is not None:
            out.setdefault((str(ep.row["policy"]), str(ep.row["condition"])), []).append(record)
    return out


def _contact(r: EpisodeRecord) -> np.ndarray:
    return contact_mask(r)


def _undisturbed_contact(r: EpisodeRecord) -> np.ndarray:
    return _contact(r) & (r.disturbance < 0) & (r.ref_force[:, 2] > 5.0)


def rmse_of(recs: list[EpisodeRecord]) -> float:
    """Mean over episodes of the F_z RMSE over undisturbed contact, N."""
    return _mean(
        [
            float(np.sqrt(np.mean((r.force_true[m, 2] - r.ref_force[m, 2]) ** 2)))
            for r in recs
            for m in [_undisturbed_contact(r)]
        ]
    )


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def _fmt(x: float, unit: str = "") -> str:
    return f"{x:.3g}{(' ' + unit) if unit else ''}"


def _fmt_n(x: float) -> str:
    """A force in N, or "- (no contact)" for NaN."""
    return _fmt(x, "N") if np.isfinite(x) else "- (no contact)"


def _window_mask(r: EpisodeRecord, name_prefix: str) -> np.ndarray:
    for i, w in enumerate(r.disturbance_windows):
        if str(w.get("name", "")).startswith(name_prefix):
            return r.disturbance == i
    return np.zeros(r.steps, dtype=bool)


IMPACT_CSV = HERE / "impact" / "impact.csv"


PER_DISTURBANCE: tuple[str, ...] = tuple(load_suite("per-disturbance").conditions)
"""The per-disturbance suite's conditions: each of the paper's disturbances alone (``vicbench list``)."""


def _in_window(r: EpisodeRecord) -> np.ndarray:
    """The ticks of the episode's one disturbance (the per-disturbance suite schedules one)."""
    return r.disturbance >= 0


def _stopped_in_window(r: EpisodeRecord) -> bool:
    return bool(r.safety_stop) and bool(r.disturbance[-1] >= 0)


def _count(recs: list[EpisodeRecord], test: Callable[[EpisodeRecord], bool]) -> str:
    return f"{sum(1 for r in recs if test(r))}/{len(recs)}"


LIFTS = ("1_slow_lift", "2_fast_lift")
SHAKES = ("3_low_freq_shake", "4_high_freq_shake")
HUMAN_STOPS = ("5_human_stop_stroke", "6_human_stop_free")


def per_disturbance_findings(recs: dict[tuple[str, str], list[EpisodeRecord]], k_min: float, eps: float) -> list[str]:
    """Findings 5-10 judged on each disturbance alone (the per-disturbance suite), as REPORT lines.

    Each finding is judged on the disturbances it speaks of (5, 10: all six; 6, 8: the lifts; 7, 9: the human
    stops) and its numbers are given for all six. 5: LS no stop in the window and a negative bias over
    undisturbed contact; 6 / 7: HS stops in the window in every episode; 8: OS no stop in the window, a lower
    F_z RMSE than LS over the window's contact ticks and a mean k_z in the window above 1.1 k_min; 9: OS no
    stop in the window and mean k_x within 10 % of k_min while grabbed; 10: OS's tank never below eps.
    """

    def get(policy: str, cond: str) -> list[EpisodeRecord]:
        return recs.get((policy, cond), [])

    def mean_in_window(rs: list[EpisodeRecord], column: Callable[[EpisodeRecord], np.ndarray]) -> float:
        return _mean([float(column(r)[_in_window(r)].mean()) for r in rs if _in_window(r).any()])

    def window_rmse(rs: list[EpisodeRecord]) -> float:
        vals = []
        for r in rs:
            m = _in_window(r) & _contact(r)
            if m.any():
                vals.append(float(np.sqrt(np.mean((r.force_true[m, 2] - r.ref_force[m, 2]) ** 2))))
        return _mean(vals)

    def bias(rs: list[EpisodeRecord]) -> float:
        return _mean(
            [
                float((r.force_true[m, 2] - r.ref_force[m, 2]).mean())
                for r in rs
                for m in [_undisturbed_contact(r)]
                if m.any()
            ]
        )

    def stops(rs: list[EpisodeRecord]) -> int:
        return sum(1 for r in rs if _stopped_in_window(r))

    cells: dict[str, list[str]] = {k: [] for k in ("5", "6", "7", "8", "9", "10")}
    holds: dict[str, dict[str, bool]] = {k: {} for k in cells}
    for d in PER_DISTURBANCE:
        ls, hs, os_ = get("LS", d), get("HS", d), get("OS", d)
        b = bias(ls)
        cells["5"].append(f"LS stops {stops(ls)}/{len(ls)}; bias {_fmt(b, 'N')}")
        holds["5"][d] = bool(ls) and stops(ls) == 0 and b < 0.0
        for key in ("6", "7"):
            cells[key].append(f"HS stops {stops(hs)}/{len(hs)}")
            holds[key][d] = bool(hs) and stops(hs) == len(hs)
        kz, rmse_os, rmse_ls = mean_in_window(os_, lambda r: r.stiffness[:, 2]), window_rmse(os_), window_rmse(ls)
        cells["8"].append(
            f"OS stops {stops(os_)}/{len(os_)}; mean k_z {kz:.0f} N/m; F_z RMSE OS {_fmt_n(rmse_os)}, "
            f"LS {_fmt_n(rmse_ls)}"
        )
        holds["8"][d] = bool(os_) and stops(os_) == 0 and rmse_os < rmse_ls and kz > 1.1 * k_min
        kx = mean_in_window(os_, lambda r: r.stiffness[:, 0])
        cells["9"].append(f"OS stops {stops(os_)}/{len(os_)}; mean k_x {kx:.0f} N/m")
        holds["9"][d] = bool(os_) and stops(os_) == 0 and kx <= 1.1 * k_min
        tmin = min((float(r.tank_energy.min()) for r in os_), default=float("nan"))
        cells["10"].append(f"OS tank min {tmin:.3f} J")
        holds["10"][d] = bool(os_) and tmin >= eps - 1e-9
    claims = {
        "5": ("5 LS compliant, under-presses", PER_DISTURBANCE),
        "6": ("6 HS stops at a table lift", LIFTS),
        "7": ("7 HS stops at a human stop", HUMAN_STOPS),
        "8": ("8 OS adapts k_z under the lifts", LIFTS),
        "9": (f"9 OS compliant at the human stop (k_min {k_min:.0f} N/m)", HUMAN_STOPS),
        "10": (f"10 tank >= eps (OS; eps {eps} J)", PER_DISTURBANCE),
    }
    lines = [
        "| finding | judged on | holds on | " + " | ".join(PER_DISTURBANCE) + " |",
        "|---|---|---|" + "|".join("---" for _ in PER_DISTURBANCE) + "|",
    ]
    for key, (claim, scope) in claims.items():
        ok = [d.split("_", 1)[0] for d in scope if holds[key][d]]
        verdict = "all" if len(ok) == len(scope) else (", ".join(ok) if ok else "none")
        scope_txt = "all six" if scope == PER_DISTURBANCE else " and ".join(d.split("_", 1)[0] for d in scope)
        lines.append(f"| {claim} | {scope_txt} | **{verdict}** | " + " | ".join(cells[key]) + " |")
    return lines


TUNING_REPORT = HERE / "REPORT_tuning.md"


def tuning_section(path: Path = TUNING_REPORT) -> list[str]:
    """The tuned OS against the paper's OS, from ``experiments/tune_study.py``'s report (its text, as a section)."""
    if not path.is_file():
        return [
            "## Tuned OS vs the paper's OS",
            "",
            f"(run `vicbench tune` and `python experiments/tune_study.py` to compare a tuned OS; no `{path.name}`)",
            "",
        ]
    text = path.read_text().strip().splitlines()
    body = text[1:]  # its own title replaced by this section's; its ### subsections stay below it
    return [
        "## Tuned OS vs the paper's OS",
        "",
        f"From [`experiments/{path.name}`]({path.name}) (`python experiments/tune_study.py`), included whole:",
        *body,
        "",
    ]


def impact_account(path: Path = IMPACT_CSV) -> tuple[str, list[str]]:
    """The account of the 2.1 Hz shake from ``experiments/impact_study.py``'s measurements (a note, a section)."""
    import pandas as pd

    if not path.is_file():
        return "", [f"(run `python experiments/impact_study.py` to measure the shake's impact physics; no {path})"]
    df = pd.read_csv(path)
    g = df.groupby(["case", "policy"], sort=False).mean(numeric_only=True)
    paper = g.xs("paper shake, sponge", level="case")
    lam, f_d = float(df["lambda_z"].mean()), float(paper["f_d"].mean())
    need = float(paper["preload_needed"].mean())
    shakes = g[g.index.get_level_values("case").str.startswith("A ")]
    half = shakes[shakes.index.get_level_values("case").str.contains("half")]
    os_shakes = shakes.xs("OS", level="policy")
    calm = os_shakes[os_shakes["preload_needed"] < os_shakes["f_d"]]
    rough = os_shakes[os_shakes["preload_needed"] >= os_shakes["f_d"]]
    sponge = g[g.index.get_level_values("case").str.startswith("paper shake,")]
    sponge_os = sponge.xs("OS", level="policy").drop(index="paper shake, smooth onset", errors="ignore")
    sponge_os = sponge_os[~sponge_os.index.str.endswith(" mm")]  # the material cases (the thickness axis below)
    onset = (
        g.loc[("paper shake, smooth onset", "OS"), "peak_force_z"]
        if ("paper shake, smooth onset", "OS") in g.index
        else float("nan")
    )
    ls = paper.loc["LS"] if "LS" in paper.index else None
    up = paper["first_upswing_peak"] if "first_upswing_peak" in paper.columns else None
    upswing = (
        f" (first upswing: OS {up['OS']:.0f} N, OS-IA {up['OS-IA']:.0f} N)"
        if up is not None and {"OS", "OS-IA"} <= set(paper.index)
        else ""
    )
    note = (
        f"the 2.1 Hz shake (4.3 cm peak to peak) accelerates the table down at up to {need / lam:.1f} m/s^2, so "
        f"keeping the pad on it needs a preload of Lambda_z a_max = {need:.1f} N (Lambda_z = {lam:.1f} kg), more "
        f"than F_d,z = {f_d:.1f} N: pressing F_d, the pad leaves the table on every downswing and the re-impacts "
        "exceed F_max; pressing enough to stay on exceeds F_max on the upswing"
        + upswing
        + ". Measured by `experiments/impact_study.py` with the safety stop off: peak true F_z "
        + ", ".join(f"{p} {paper.loc[p, 'peak_force_z']:.0f} N" for p in paper.index)
        + "; LS, at k_min throughout, also peaks at "
        + (f"{ls['peak_force_z']:.0f} N with {ls['contact_losses']:.0f} contact losses" if ls is not None else "-")
        + ", so the cause is not the QP raising k_z: the table's motion through the end-effector's inertia sets "
        "the force, not the stiffness."
    )
    section = [
        "## The 2.1 Hz shake: what sets the peak force",
        "",
        f"From `experiments/impact_study.py` ({len(df)} runs; `experiments/impact/impact.md` has every row): one "
        "stroke shaken, the safety stop off so the full force shows.",
        "",
        f"* **The preload criterion predicts the contact losses.** Across the shakes OS met, the {len(calm)} with "
        f"Lambda_z a_max < F_d had {calm['contact_losses'].max():.0f} contact losses at most and peaked at "
        f"{calm['peak_force_z'].max():.0f} N at most; the {len(rough)} with Lambda_z a_max >= F_d lost contact "
        f"{rough['contact_losses'].min():.0f} to {rough['contact_losses'].max():.0f} times and peaked at "
        f"{rough['peak_force_z'].min():.0f} to {rough['peak_force_z'].max():.0f} N.",
        f"* **The foam's material does not change the verdict at 20-40 mm; its thickness does (below).** On the "
        f"paper's shake OS peaked at {sponge_os['peak_force_z'].min():.0f} to {sponge_os['peak_force_z'].max():.0f} N "
        "over the three presets (20-40 mm), half and double the plateau stress and hysteresis 0.1 to 0.6: above "
        "F_max = 60 N with every one of those pads.",
        f"* **The shake's abrupt start does not matter.** Ramping the amplitude in over the first cycle gives OS "
        f"{onset:.0f} N against {paper.loc['OS', 'peak_force_z']:.0f} N.",
        "* **Reading A as half amplitude** (8.6 cm peak to peak) doubles the acceleration; smallest peak over "
        "the policies: "
        + ", ".join(
            f"{f:g} Hz {half.xs(c, level='case')['peak_force_z'].min():.0f} N"
            for c, f in dict.fromkeys(zip(half.index.get_level_values("case"), half["frequency"], strict=True))
        )
        + ".",
    ]
    if "OS-IA" in paper.index and "first_upswing_peak" in paper.columns:
        os_row, ia_row = paper.loc["OS"], paper.loc["OS-IA"]
        section.append(
            "* **The preload that keeps the pad on the table is too much for the upswing.** Staying on needs at least "
            f"Lambda_z a_max = {need:.0f} N; on the upswing the same preload plus the inertial force (and the "
            "damping force of the table's speed) must stay below F_max. Both sides measured: OS, pressing about "
            f"F_d, stays at {os_row['first_upswing_peak']:.0f} N on the first upswing but loses contact "
            f"{os_row['first_loss_s']:.2f} s into the shake; OS-IA, preloading Lambda_z a, keeps contact "
            f"({ia_row['contact_losses']:.0f} losses) but reaches {ia_row['first_upswing_peak']:.0f} N on the first "
            "upswing."
        )
    if "OS-IA" in paper.index:
        section.append(
            f"* **Impact-aware OS** (`OS-IA`, a labelled extension: preload Lambda_z a for the measured "
            f"acceleration, inertia in the F_max row): on the paper's shake {paper.loc['OS-IA', 'peak_force_z']:.0f} N "
            f"and {paper.loc['OS-IA', 'contact_losses']:.0f} contact losses, against OS's "
            f"{paper.loc['OS', 'peak_force_z']:.0f} N and {paper.loc['OS', 'contact_losses']:.0f}."
        )
    section += thickness_account(df)
    return note, section


def thickness_account(df: Any) -> list[str]:
    """The impact study's thickness axis and its mechanism ablation, as REPORT lines (empty without them)."""
    if "group" not in df.columns or not (df["group"] == "thickness").any():
        return []
    th = df[df["group"] == "thickness"].copy()
    th["mm"] = (th["pad_thickness"] * 1000).round().astype(int)
    g = th.groupby(["mm", "policy"]).mean(numeric_only=True)
    mms = sorted(th["mm"].unique())
    pols = [p for p in ("LS", "HS", "OS", "OS-IA") if p in set(th["policy"])]
    runs = int(th.groupby(["mm", "policy"]).size().min())
    lines = [
        "",
        "### The pad's thickness",
        "",
        f"The paper's shake (2.12 Hz, 4.3 cm peak to peak, 2 s into stroke 1, safety stop off; {runs} seed(s) per "
        "cell) on the default foam at each thickness: peak true F_z, whether the estimate would have stopped the "
        "run (F_ext_hat > F_max), contact losses, the pad's compression at the shake's start (its free "
        "decompression travel: how far the table may drop before the pad leaves it) against the table's half "
        "stroke, and the largest strain reached in the shake against the densification strain "
        "(`experiments/impact/impact_thickness.png`).",
        "",
        "| pad | " + " | ".join(f"{p} peak / stop / losses" for p in pols) + " | OS preload travel vs half stroke | "
        "OS max strain (eps_D) |",
        "|---|" + "|".join("---" for _ in pols) + "|---|---|",
    ]
    for mm in mms:
        cells = []
        for p in pols:
            r = g.loc[(mm, p)]
            cells.append(f"{r['peak_force_z']:.0f} N / {'yes' if r['would_stop'] >= 0.5 else 'no'} / "
                         f"{r['contact_losses']:.0f}")  # fmt: skip
        o = g.loc[(mm, "OS")] if (mm, "OS") in g.index else None
        travel = f"{o['preload_compression'] * 1000:.1f} vs {o['half_stroke'] * 1000:.1f} mm" if o is not None else "-"
        strain = f"{o['max_strain']:.2f} ({o['densification_strain']:.2f})" if o is not None else "-"
        lines.append(f"| {mm} mm | " + " | ".join(cells) + f" | {travel} | {strain} |")
    f_max = 60.0
    below = {p: [mm for mm in mms if (mm, p) in g.index and g.loc[(mm, p), "peak_force_z"] <= f_max] for p in pols}
    lines += [
        "",
        "Thicknesses at which the peak stays within F_max = 60 N: "
        + "; ".join(f"{p} {', '.join(f'{m} mm' for m in below[p]) or 'none'}" for p in pols)
        + ".",
    ]
    mech = df[df["group"] == "mechanism"]
    if len(mech):
        mg = mech.groupby(["case", "policy"]).mean(numeric_only=True)
        lines += [
            "",
            "Mechanism, by ablation (one change each): the thickness changes both the pad's stiffness (a thicker "
            "pad of the same foam is softer, F at a given compression ~ 1/h) and its travel to densification. "
            "Stiffening the 80 mm pad's foam by 80/30 gives it the 30 mm pad's initial stiffness with 80 mm of "
            "travel; softening the 30 mm pad's foam by 30/80 gives it the 80 mm pad's initial stiffness with "
            "30 mm of travel:",
            "",
            "| case | " + " | ".join(f"{p} peak / losses" for p in pols) + " | OS max strain | OS preload travel |",
            "|---|" + "|".join("---" for _ in pols) + "|---|---|",
        ]
        rows = [(f"{mm} mm (default foam)", g, (mm,)) for mm in (30, 80) if mm in mms]
        rows += [(c, mg, (c,)) for c in dict.fromkeys(mech["case"])]
        for label, table, key in rows:
            cells = []
            for p in pols:
                k = (*key, p)
                cells.append(
                    f"{table.loc[k, 'peak_force_z']:.0f} N / {table.loc[k, 'contact_losses']:.0f}"
                    if k in table.index
                    else "-"
                )
            o = (*key, "OS")
            strain = f"{table.loc[o, 'max_strain']:.2f}" if o in table.index else "-"
            travel = f"{table.loc[o, 'preload_compression'] * 1000:.1f} mm" if o in table.index else "-"
            lines.append(f"| {label} | " + " | ".join(cells) + f" | {strain} | {travel} |")
        keys = {
            "thick": (g, (80, "OS")),
            "stiff": (mg, ("80 mm, 30 mm's stiffness", "OS")),
            "soft": (mg, ("30 mm, 80 mm's stiffness", "OS")),
        }
        if all(k in t.index for t, k in keys.values()):
            v = {n: t.loc[k] for n, (t, k) in keys.items()}
            eps_d = float(v["thick"]["densification_strain"])
            half = float(v["thick"]["half_stroke"]) * 1000

            def desc(r: Any) -> str:
                return (
                    f"travel {r['preload_compression'] * 1000:.1f} mm, {r['contact_losses']:.0f} contact losses, "
                    f"strain {r['max_strain']:.2f}: {r['peak_force_z']:.0f} N"
                )

            lines += [
                "",
                f"For OS a low peak needs both: free decompression travel near the table's half stroke "
                f"({half:.1f} mm), so the pad stays on the table on the downswing, and a strain on the upswing well "
                f"below densification (eps_D = {eps_d:.2f}). The 80 mm pad has both ({desc(v['thick'])}); with the "
                f"30 mm pad's stiffness it stays far from densification but loses the travel ({desc(v['stiff'])}); "
                f"the 30 mm pad with the 80 mm pad's stiffness has the travel but bottoms out ({desc(v['soft'])}).",
            ]
    return lines


def evaluate(recs: dict[tuple[str, str], list[EpisodeRecord]], impact_note: str = "") -> list[dict[str, str]]:
    """Each finding: statement, measured numbers, verdict, note."""
    get: Callable[[str, str], list[EpisodeRecord]] = lambda p, c: recs.get((p, c), [])  # noqa: E731
    rows: list[dict[str, str]] = []

    def add(section: str, claim: str, measured: str, ok: bool | None, note: str = "") -> None:
        verdict = "n/a" if ok is None else ("reproduced" if ok else "not reproduced")
        rows.append({"section": section, "claim": claim, "measured": measured, "verdict": verdict, "note": note})

    # --- nominal -------------------------------------------------------------------------------
    def bias(p: str, c: str) -> float:
        vals = []
        for r in get(p, c):
            m = _undisturbed_contact(r)
            vals.append(float(np.mean(r.force_true[m, 2] - r.ref_force[m, 2])))
        return _mean(vals)

    def rmse(p: str, c: str, mask: Callable[[EpisodeRecord], np.ndarray] = _undisturbed_contact) -> float:
        vals = []
        for r in get(p, c):
            m = mask(r)
            vals.append(float(np.sqrt(np.mean((r.force_true[m, 2] - r.ref_force[m, 2]) ** 2))))
        return _mean(vals)

    def stick_slip(p: str, c: str) -> float:
        vals = []
        for r in get(p, c):
            m = _undisturbed_contact(r)
            fx = r.force_true[:, 0]
            kernel = np.ones(200) / 200
            hp = fx - np.convolve(fx, kernel, mode="same")
            vals.append(float(np.sqrt(np.mean(hp[m] ** 2))))
        return _mean(vals)

    b_ls, b_hs, b_os = bias("LS", "nominal"), bias("HS", "nominal"), bias("OS", "nominal")
    add(
        "nominal",
        "LS cannot reach the desired z force",
        f"mean F_z - F_d,z in contact: LS {_fmt(b_ls, 'N')}",
        b_ls < -3.0,
    )
    ss = {p: stick_slip(p, "nominal") for p in ("LS", "HS", "OS")}
    add(
        "nominal",
        "HS presses too hard and shows stick-slip along x",
        f"bias HS {_fmt(b_hs, 'N')}; stick-slip (RMS of high-passed F_x) HS {_fmt(ss['HS'], 'N')}, "
        f"LS {_fmt(ss['LS'], 'N')}, OS {_fmt(ss['OS'], 'N')}",
        b_hs > 3.0 and ss["HS"] > 1.5 * max(ss["LS"], ss["OS"]),
        "where the stick-slip comes from, by ablation (the pad's contact, the friction law): the section "
        "*Where the nominal stick-slip comes from* below",
    )
    r_ls, r_hs, r_os = rmse("LS", "nominal"), rmse("HS", "nominal"), rmse("OS", "nominal")
    free_k = []
    for r in get("OS", "nominal"):
        free = (r.phase % 2 == 1) & (r.ref_force[:, 2] < 1.0)
        free_k.append(float(np.mean(r.stiffness[free])))
    add(
        "nominal",
        "OS tracks the force and stays compliant in free motion",
        f"F_z RMSE in contact: OS {_fmt(r_os, 'N')}, LS {_fmt(r_ls, 'N')}, HS {_fmt(r_hs, 'N')} (bias OS "
        f"{_fmt(b_os, 'N')}); mean k in free motion OS {_fmt(_mean(free_k), 'N/m')}",
        r_os < min(r_ls, r_hs) and _mean(free_k) < 300.0,
    )
    eps = 0.4
    tmins = [float(r.tank_energy.min()) for r in get("OS", "nominal")]
    trend = [float(r.tank_energy[-1] - r.tank_energy[0]) for r in get("OS", "nominal")]
    add(
        "nominal",
        "the tank never falls below eps and trends upward (OS)",
        f"OS tank min {_fmt(min(tmins) if tmins else float('nan'), 'J')} (eps {eps} J); final - initial "
        f"{_fmt(_mean(trend), 'J')}",
        bool(tmins) and min(tmins) >= eps - 1e-9 and _mean(trend) > 0,
    )

    # --- disturbed --------------------------------------------------------------------------------
    ls_d = get("LS", "disturbed")
    ls_peak = max((float(np.abs(r.force_true).max()) for r in ls_d), default=float("nan"))
    add(
        "disturbed",
        "LS stays compliant but under-presses",
        f"LS safety stops {sum(r.safety_stop for r in ls_d)}/{len(ls_d)}; bias outside disturbances "
        f"{_fmt(bias('LS', 'disturbed'), 'N')}; peak force {_fmt(ls_peak, 'N')}",
        bool(ls_d) and not any(r.safety_stop for r in ls_d) and bias("LS", "disturbed") < -3.0,
        "; ".join(
            f"LS stopped ({r.stop_reason}) at {r.stop_time:.2f} s in "
            f"{r.disturbance_windows[int(r.disturbance[-1])]['name']}"
            for r in ls_d
            if r.safety_stop and r.disturbance[-1] >= 0
        )
        + (f": {impact_note}" if impact_note and any(r.safety_stop for r in ls_d) else ""),
    )
    hs_d = get("HS", "disturbed")
    stops = [(r.stop_reason, r.disturbance[-1], r.stop_time) for r in hs_d]
    lift_stop = all(r.safety_stop and r.disturbance[-1] == 0 for r in hs_d) and bool(hs_d)
    add(
        "disturbed",
        "HS exceeds F_max as soon as the table is lifted (safety stop)",
        "HS stops: " + ", ".join(f"{s} in disturbance {d + 1} at {t:.2f} s" for s, d, t in stops),
        lift_stop,
    )
    hs_h = get("HS", "human")
    add(
        "disturbed",
        "HS exceeds F_max when the human stops the end-effector (safety stop)",
        "HS (human-only program) stops: "
        + ", ".join(f"{r.stop_reason} at {r.stop_time:.2f} s" for r in hs_h if r.safety_stop)
        + f" ({sum(r.safety_stop for r in hs_h)}/{len(hs_h)})",
        bool(hs_h) and all(r.safety_stop and r.stop_reason == "force_limit_x" for r in hs_h),
    )
    os_d = get("OS", "disturbed")
    r_os_d, r_ls_d = rmse("OS", "disturbed", _contact), rmse("LS", "disturbed", _contact)
    lifts = []
    for r in os_d:
        for name in ("1_", "2_", "3_"):
            m = _window_mask(r, name)
            if m.any():
                lifts.append(float(np.mean(r.stiffness[m, 2])))
    os_stops = [
        f"{r.stop_reason} in disturbance {r.disturbance[-1] + 1} at {r.stop_time:.2f} s" for r in os_d if r.safety_stop
    ]
    add(
        "disturbed",
        "OS adapts k_z to keep tracking the force under table lifts",
        f"F_z RMSE in contact phases OS {_fmt(r_os_d, 'N')} vs LS {_fmt(r_ls_d, 'N')} (OS over the part it "
        f"completed); mean k_z during lifts 1-3 {_fmt(_mean(lifts), 'N/m')}; OS safety stops: "
        f"{', '.join(os_stops) or 'none'}",
        bool(os_d) and r_os_d < r_ls_d and not os_stops,
        ""
        if not os_stops
        else (
            "in this program OS stops "
            + ", ".join(
                f"{r.stop_time - float(w['t0']):.2f} s after its shake starts (first upswing: "
                f"{0.5 / float(w.get('frequency', float('nan'))):.2f} s)"
                for r in os_d
                if r.safety_stop and r.disturbance[-1] >= 0
                for w in [r.disturbance_windows[int(r.disturbance[-1])]]
            )
            + "; "
            + (impact_note or "see the impact study")
        ),
    )
    kx_human = []
    stop_in_human = 0
    for r in get("OS", "human"):
        for name in ("5_", "6_"):
            m = _window_mask(r, name)
            if m.any():
                kx_human.append(float(np.mean(r.stiffness[m, 0])))
        stop_in_human += int(r.safety_stop)
    add(
        "disturbed",
        "OS keeps k_x low, so the human stop is compliant",
        f"OS mean k_x while grabbed {_fmt(_mean(kx_human), 'N/m')}; OS safety stops in the human program "
        f"{stop_in_human}/{len(get('OS', 'human'))}",
        bool(kx_human) and _mean(kx_human) < 400.0 and stop_in_human == 0,
    )
    tmins_d = [float(r.tank_energy.min()) for r in os_d + get("OS", "human")]
    covered = _mean([float((r.t[-1] + r.t[1] - r.t[0]) / r.duration) for r in os_d])
    add(
        "disturbed",
        "the tank stays above eps (OS)",
        f"OS tank min {_fmt(min(tmins_d) if tmins_d else float('nan'), 'J')}; the disturbed OS episodes cover "
        f"{covered:.0%} of the task before their safety stop (the human program: all of it)",
        bool(tmins_d) and min(tmins_d) >= eps - 1e-9,
        "" if covered > 0.999 else "verified only over the part of the disturbed task that OS completed (see 8).",
    )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run-dir", default="runs/paper", help="results folder (resumable)")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--report", default=str(HERE / "REPORT.md"))
    args = ap.parse_args()
    run_dir = Path(args.run_dir)

    suite = dataclasses.replace(load_suite("default"), seeds=tuple(range(args.seeds)))
    human = [d for d in paper_disturbances() if d.name.startswith(("5_", "6_"))]
    human_kwargs = {"disturbances": [{"type": d.type, **dataclasses.asdict(d)} for d in human]}
    suite = dataclasses.replace(
        suite,
        conditions=(*suite.conditions, "human"),
        env_ids={**suite.env_ids, "human": vicbench.ENV_IDS["disturbed"]},
        condition_kwargs={**suite.condition_kwargs, "human": human_kwargs},
    )
    result = run_suite(suite, run_dir, workers=args.workers)
    impact_note, impact_section = impact_account()
    main_records = _records(run_dir)
    rows = evaluate(main_records, impact_note)

    # Extension (not in the paper): OS with the damping the controller applies in its QP and tank.
    applied = dataclasses.replace(
        suite,
        name="applied_damping",
        policies=(PolicySpec("OS", {"damping": "applied"}, "OS-D"),),
        env_kwargs={**suite.env_kwargs, "params": {"tank_damping": "applied"}},
        condition_kwargs={
            "disturbed": {"params": {"tank_damping": "applied", "randomize_disturbances": True}},
            "human": human_kwargs,
        },
    )
    applied_dir = run_dir / "applied_damping"
    applied_result = run_suite(applied, applied_dir, workers=args.workers)
    ext = _records(applied_dir)
    ext_lines = []
    for cond in ("nominal", "disturbed", "human"):
        recs = ext.get(("OS-D", cond), [])
        if not recs:
            continue
        m = [_undisturbed_contact(r) for r in recs]
        rmse_v = _mean(
            [
                float(np.sqrt(np.mean((r.force_true[k, 2] - r.ref_force[k, 2]) ** 2)))
                for r, k in zip(recs, m, strict=True)
            ]
        )
        stops = [
            f"{r.stop_reason} in disturbance {int(r.disturbance[-1]) + 1} at {r.stop_time:.2f} s"
            for r in recs
            if r.safety_stop
        ]
        ext_lines.append(
            f"| {cond} | {_fmt(rmse_v, 'N')} | {min(float(r.tank_energy.min()) for r in recs):.3f} J | "
            f"{len(stops)}/{len(recs)}{(': ' + ', '.join(stops)) if stops else ''} |"
        )

    # Extension (not in the paper): the impact-aware OS (preload and inertia in the F_max row), same seeds.
    impact = dataclasses.replace(
        suite, name="impact_aware", policies=(PolicySpec("OS", {"impact_aware": True}, "OS-IA"),)
    )
    impact_dir = run_dir / "impact_aware"
    impact_result = run_suite(impact, impact_dir, workers=args.workers)
    ia = _records(impact_dir)
    ia_lines = []
    for cond in ("nominal", "disturbed", "human"):
        recs = ia.get(("OS-IA", cond), [])
        base = main_records.get(("OS", cond), [])
        if not recs:
            continue
        stops = [f"{r.stop_reason} in disturbance {int(r.disturbance[-1]) + 1}" for r in recs if r.safety_stop]
        ia_lines.append(
            f"| {cond} | {rmse_of(recs):.2f} N (OS {rmse_of(base):.2f} N) | "
            f"{_mean([float(np.abs(r.force_true[:, 2]).max()) for r in recs]):.1f} N "
            f"(OS {_mean([float(np.abs(r.force_true[:, 2]).max()) for r in base]):.1f} N) | "
            f"{min(float(r.tank_energy.min()) for r in recs):.3f} J | "
            f"{len(stops)}/{len(recs)}{(': ' + ', '.join(stops)) if stops else ''} |"
        )

    # Findings 5-10 on each disturbance alone: the per-disturbance suite, same seeds.
    per_dist = dataclasses.replace(load_suite("per-disturbance"), seeds=tuple(range(args.seeds)), figures=False)
    per_dist_dir = run_dir / "per-disturbance"
    per_dist_result = run_suite(per_dist, per_dist_dir, workers=args.workers)
    qp = vicbench.StiffnessQPParams()
    per_dist_lines = per_disturbance_findings(_records(per_dist_dir), float(qp.k_min[0]), float(qp.eps))
    n_per_dist = len(per_dist_result.ran) + len(per_dist_result.skipped)
    matrix = per_dist_dir / "summary.md"
    matrix_text = matrix.read_text().split("## Per disturbance", 1)[-1] if matrix.is_file() else ""

    lines = [
        "# Reproducing the paper's findings in simulation",
        "",
        f"Generated by `python experiments/reproduce_paper.py` on {datetime.date.today().isoformat()} "
        f"(vicbench {vicbench.__version__}); {len(result.ran) + len(result.skipped)} episodes in `{run_dir}`, "
        f"{args.seeds} seeds per policy and condition. Conditions: nominal (Fig. 5), disturbed (the six "
        "disturbances of Fig. 6, randomised per seed within the paper's measured spans) and human "
        "(disturbances 5 and 6 only, as in Fig. 6 (c2)). Numbers are means over seeds, from MuJoCo's true "
        "contact forces. Contact phases exclude the disturbance windows where stated.",
        "",
        "| | finding (the paper's Sec. IV) | measured | verdict |",
        "|---|---|---|---|",
    ]
    for i, row in enumerate(rows, 1):
        lines.append(f"| {i} | {row['section']}: {row['claim']} | {row['measured']} | **{row['verdict']}** |")
    notes = [(i, r["note"]) for i, r in enumerate(rows, 1) if r["note"]]
    if notes:
        lines += ["", "## Where the simulation differs", ""]
        lines += [f"* Finding {i}: {note}" for i, note in notes]
    lines += [
        "",
        "## Findings 5-10 on each disturbance alone",
        "",
        "In the disturbed program every policy safety-stops at disturbance 4, so 5 and 6 are never met there. The "
        f"built-in suite `per-disturbance` (`vicbench run --suite per-disturbance`; {n_per_dist} "
        f"episodes in `{per_dist_dir}`, {args.seeds} seeds) runs LS, HS and OS on the task with one disturbance "
        "each, drawn per seed exactly as in `disturbed`. Stops count the safety stops inside the disturbance's "
        "window; means are over the window's ticks, the F_z RMSE over its contact ticks; the bias is F_z - F_d,z "
        "over undisturbed contact. Each finding is judged on the disturbances it speaks of (`judged on`; "
        "`experiments/reproduce_paper.py`'s `per_disturbance_findings` states each test) and its numbers are given "
        "for all six.",
        "",
        *per_dist_lines,
        "",
        "The suite's matrix (safety stops in the window k/n, mean peak true |F|, F_z RMSE over the window's contact):",
        "",
        matrix_text.split("\n", 1)[-1].strip() if matrix_text else "(no summary.md)",
    ]
    lines += ["", *foam_law_lines([run_dir, applied_dir, impact_dir, per_dist_dir])]
    lines += ["", *impact_section]
    thickness_md = HERE / "thickness/thickness.md"
    if thickness_md.is_file():  # written by experiments/thickness_study.py
        lines += ["", thickness_md.read_text().strip()]
    stick_md = HERE / "stick_slip.md"
    if stick_md.is_file():  # written by experiments/stick_slip_ablation.py (finding 2's stick-slip, by ablation)
        lines += ["", stick_md.read_text().strip()]
    lines += [
        "",
        "## Extension: OS with the damping the controller applies",
        "",
        "Not in the paper. The QP's interaction model and tank row use eq. (16), `d = 2 0.707 sqrt(k_prev)` "
        "(unit mass), while the controller applies double-diagonalisation damping with the whole-body "
        "Cartesian inertia, 2-2.6x larger. `OS-D` feeds the applied damping to the QP (its damping term "
        '`obs["damping_force_prev"]` = D_prev xd of the full translational matrix), and the environment\'s tank '
        'uses it too (`tank_damping="applied"`: dissipation xd^T D_prev xd). Same seeds and '
        "conditions; F_z RMSE over undisturbed contact:",
        "",
        "| condition | F_z RMSE | tank min | safety stops |",
        "|---|---|---|---|",
        *ext_lines,
        "",
        "## Extension: impact-aware OS",
        "",
        "Not in the paper (`OptimalStiffness(impact_aware=True)`, `vicbench/policies/impact_guard.py`): during a "
        "stroke it presses with at least Lambda_z a_env (the inertial force of the end-effector's recent "
        "acceleration) and adds eq. (9)'s inertia to the F_max row, keeping the tank row. Same seeds; F_z RMSE "
        "over undisturbed contact and the peak true |F_z|:",
        "",
        "| condition | F_z RMSE | peak F_z | tank min | safety stops |",
        "|---|---|---|---|---|",
        *ia_lines,
        "",
        *tuning_section(),
        "## RL comparator and the passivity shield",
        "",
        "RL, RL+shield, OS, LS and HS on the nominal, the paper's disturbed and random programs (same seeds and "
        "metrics), the learning curve against hours of simulated experience and the shield's passivity table: "
        "[`experiments/REPORT_rl.md`](REPORT_rl.md), written by `python experiments/rl_study.py`.",
        "",
        "## Summary table",
        "",
        result.report.markdown if result.report else "",
        "",
        applied_result.report.markdown if applied_result.report else "",
        "",
        impact_result.report.markdown if impact_result.report else "",
        "",
    ]
    atomic_write_text(Path(args.report), "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
