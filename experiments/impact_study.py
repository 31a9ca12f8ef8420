"""The impact physics of the disturbed task: what sets the peak force of a shaken table.

For LS, HS, OS and the impact-aware OS (``OS-IA``, a labelled extension), one stroke of the nominal
task is shaken (``TableShake`` 2 s into the first stroke) while the sponge and the shake vary:

* sponge: the three presets, the default sponge with less/more hysteresis, and with half/double its
  plateau stress (CLD 40 %);
* thickness: the default sponge's foam at 20, 30 (the default), 45, 60 and 80 mm (``pad_thickness``);
* mechanism (an ablation of the thickness effect, the suspected cause changed alone): an 80 mm pad whose
  foam is stiffened by 80/30 (the 30 mm pad's initial stiffness with 80 mm of travel) and a 30 mm pad whose
  foam is softened by 30/80 (the 80 mm pad's initial stiffness with 30 mm of travel); reported per run are
  the pad's compression at the shake's start (``preload_compression``), its largest strain during the shake
  (``max_strain``, against the densification strain ``densification_strain``) and the free decompression
  travel (the preload compression) against the table's half stroke (``half_stroke``);
* shake: the paper's disturbance 4 (A = 0.043 m, f = 2.12 Hz) with A read as peak to peak (as the
  environment does) and as half amplitude (0.086 m peak to peak), at 1.0, 1.5 and 2.12 Hz; and the
  paper's shake with a smooth onset (amplitude ramped in over its first cycle) to separate the shake's
  abrupt start (its acceleration jumps to A/2 w^2 at t0) from the steady shaking.

The safety stop is disabled (``safety_stop=False``) so every run shows its full force: reported are the
peak true contact force, the time above F_max, the contact losses during the shake, whether the robot's
estimate would have stopped it, and the analytic preload bound ``Lambda_z a_max`` (the force needed to
keep the end-effector on a table that accelerates down at ``a_max``) against the desired force F_d.

    python experiments/impact_study.py [--out experiments/impact] [--seeds 2] [--workers 2]
        [--groups sponge,shake,thickness,mechanism] [--merge]

``--groups`` runs only those case groups; ``--merge`` keeps the rows of the other groups already in
``impact.csv`` (so one group can be rerun alone) and rewrites the tables and figures from the union.

Writes ``impact.csv``, ``impact.png`` and the table ``experiments/impact/impact.md`` (into ``--out``, by default
``experiments/impact``) and ends with ``RESULT {json}``.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
POLICIES: dict[str, tuple[str, dict[str, Any]]] = {
    "LS": ("LS", {}),
    "HS": ("HS", {}),
    "OS": ("OS", {}),
    "OS-IA": ("OS", {"impact_aware": True}),
}
SHAKE_DELAY = 2.0  # s into the first stroke
SHAKE_DURATION = 3.8  # s, as the paper's disturbance 4


@dataclass(frozen=True)
class Case:
    """One sponge x shake configuration."""

    name: str
    group: str
    amplitude_pp: float = 0.043
    frequency: float = 2.12
    smooth_onset: bool = False
    preset: str = "sponge"
    foam: dict[str, float] | None = None
    thickness: float | None = None  # m; None: the preset's


THICKNESSES_MM: tuple[int, ...] = (20, 30, 45, 60, 80)
DEFAULT_CLD40 = 2800.0  # Pa, the default sponge's (vicbench.robot.foam)


def cases() -> list[Case]:
    out = [Case("paper shake, sponge", "sponge")]
    out += [Case(f"paper shake, {p}", "sponge", preset=p) for p in ("stiff_pad", "soft_foam")]
    out += [Case(f"paper shake, hysteresis {h}", "sponge", foam={"hysteresis": h}) for h in (0.1, 0.6)]
    out += [Case(f"paper shake, CLD40 x{s}", "sponge", foam={"cld40": 2800.0 * s}) for s in (0.5, 2.0)]
    for reading, a_pp in (("pp", 0.043), ("half", 0.086)):
        for f in (1.0, 1.5, 2.12):
            if reading == "pp" and f == 2.12:
                continue  # the first case
            out.append(Case(f"A {a_pp} m p-p ({reading}), {f} Hz", "shake", amplitude_pp=a_pp, frequency=f))
    out.append(Case("paper shake, smooth onset", "shake", smooth_onset=True))
    out += [Case(f"paper shake, {t} mm", "thickness", thickness=t / 1000.0) for t in THICKNESSES_MM]
    out += [
        Case("80 mm, 30 mm's stiffness", "mechanism", thickness=0.08, foam={"cld40": DEFAULT_CLD40 * 80 / 30}),
        Case("30 mm, 80 mm's stiffness", "mechanism", thickness=0.03, foam={"cld40": DEFAULT_CLD40 * 30 / 80}),
    ]
    return out


def _smooth_onset_class() -> type:
    from vicbench.envs.disturbances import TableShake

    class SmoothOnsetShake(TableShake):
        """A ``TableShake`` whose amplitude ramps in over the first cycle and out over the last (an ablation)."""

        def schedule(self, windows: list[tuple[float, float]], rng: Any) -> Any:
            inner = super().schedule(windows, rng)
            period = 1.0 / inner.frequency
            original = inner.table_offset

            def offset(t: float) -> float:
                tau, rest = t - inner.t0, inner.t1 - t
                ramp = min(1.0, max(0.0, tau / period), max(0.0, rest / period))
                return (0.5 - 0.5 * math.cos(math.pi * ramp)) * original(t)

            inner.table_offset = offset
            return inner

    return SmoothOnsetShake


def _env_kwargs(case: Case) -> dict[str, Any]:
    from vicbench.robot.foam import FoamMaterial

    params: dict[str, Any] = {"safety_stop": False, "scene.sponge.preset": case.preset}
    if case.thickness is not None:
        params["scene.sponge.thickness"] = case.thickness
    if case.foam is not None:
        kw = dict(case.foam)
        if "cld40" in kw:
            material = FoamMaterial.from_cld40(kw.pop("cld40"), 25.0)
        else:
            material = FoamMaterial()
        params["scene.sponge.foam"] = replace(material, **kw)
    return {"params": params}


def run_one(job: tuple[Case, str, int]) -> dict[str, Any]:
    import gymnasium as gym

    import vicbench  # noqa: F401  (registers the environments)
    from vicbench.envs.disturbances import TableShake
    from vicbench.metrics import compute_metrics
    from vicbench.policies import make_policy
    from vicbench.policies.impact_guard import cartesian_inertia_z

    case, label, seed = job
    name, pkw = POLICIES[label]
    kind = _smooth_onset_class() if case.smooth_onset else TableShake
    shake = kind(
        name="shake", phase=0, delay=SHAKE_DELAY, amplitude=case.amplitude_pp, frequency=case.frequency,
        duration=SHAKE_DURATION,
    )  # fmt: skip
    program = [shake]
    probe = gym.make("vicbench/TableCleaning-v0", disturbances=program, **_env_kwargs(case))
    t0 = probe.unwrapped.reference.windows[0][0] + SHAKE_DELAY
    probe.close()
    env = gym.make(
        "vicbench/TableCleaning-v0",
        disturbances=program,
        max_episode_seconds=t0 + SHAKE_DURATION + 1.0,
        **_env_kwargs(case),
    )
    policy = make_policy(name, env, **pkw)
    obs, _ = env.reset(seed=seed)
    policy.reset(seed=seed)
    plant = env.unwrapped.loop.plant
    law = plant.foam.law
    compression: list[float] = []  # the pad's compression each tick (the law's d)
    if env.unwrapped.params.decision_every != 1:
        raise RuntimeError("impact_study: one tick per step, so that each step's compression can be read")
    done = False
    while not done:
        obs, _, term, trunc, _ = env.step(policy.act(obs))
        compression.append(plant.foam.compression)  # of the step just taken (set between mj_step1 and 2)
        done = term or trunc
    rec = env.unwrapped.episode_record()
    lam = cartesian_inertia_z(env)
    env.close()
    win = (rec.t >= t0) & (rec.t < t0 + SHAKE_DURATION + 0.5)
    sub = np.flatnonzero(win)
    m = compute_metrics(rec)
    f_max = rec.force_max[2]
    fz = rec.force_true[win, 2]
    lift = rec.table_lift
    acc = np.zeros_like(lift)
    acc[1:-1] = np.diff(lift, 2) / 1e-6
    a_down = float(-acc[win].min())  # largest downward table acceleration
    contact = rec.in_contact[win]
    losses = sum(1 for a, b in _runs(~contact) if b - a >= 5)
    f_d = float(np.mean(rec.ref_force[win, 2]))
    upswing = (rec.t >= t0) & (rec.t < t0 + 0.5 / case.frequency)  # the table's first rise
    gaps = [a for a, b in _runs(~rec.in_contact[sub]) if b - a >= 5]
    d = np.asarray(compression)
    h = law.thickness
    start = int(np.searchsorted(rec.t, t0))
    preload = float(np.mean(d[max(0, start - 200) : start]))  # the last 0.2 s before the shake
    return {
        "case": case.name,
        "group": case.group,
        "policy": label,
        "seed": seed,
        "amplitude_pp": case.amplitude_pp,
        "frequency": case.frequency,
        "preset": case.preset,
        "pad_thickness": h,
        "peak_force_z": float(np.max(np.abs(fz))),
        "time_above_fmax": float(np.count_nonzero(np.abs(rec.force_true[win]) > f_max) * 1e-3),
        "contact_losses": losses,
        "would_stop": bool(np.any(np.abs(rec.force_est[sub]) > np.asarray(rec.force_max))),
        "f_d": f_d,
        "lambda_z": lam,
        "a_max_down": a_down,
        "preload_needed": lam * a_down,
        "first_upswing_peak": float(np.max(np.abs(rec.force_true[upswing, 2]))),
        "first_loss_s": float(gaps[0] * 1e-3) if gaps else float("nan"),
        "mean_k_z": float(np.mean(rec.stiffness[win, 2])),
        "force_rmse_z": m["force_rmse_z"],
        "preload_compression": preload,
        "half_stroke": case.amplitude_pp / 2.0,
        "max_strain": float(np.max(d[win]) / h),
        "densification_strain": float(law.material.densification_strain),
        "pad_limit_ticks": int(np.count_nonzero(rec.pad_limit[win])),
        "foam_law_gap": float(m["foam_law_gap"]),
    }


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    from vicbench.metrics import runs

    return runs(mask)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=HERE / "impact")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--policies", default=",".join(POLICIES))
    ap.add_argument("--groups", default="sponge,shake,thickness,mechanism", help="case groups to run")
    ap.add_argument("--merge", action="store_true", help="keep the other groups' rows of an existing impact.csv")
    args = ap.parse_args()
    import pandas as pd

    labels = [p for p in args.policies.split(",") if p]
    groups = [g for g in args.groups.split(",") if g]
    known = sorted({c.group for c in cases()})
    if set(groups) - set(known):
        raise SystemExit(f"--groups: unknown group(s) {sorted(set(groups) - set(known))}; known: {known}")
    jobs = [(c, p, s) for c in cases() if c.group in groups for p in labels for s in range(args.seeds)]
    start = time.perf_counter()
    with mp.get_context("spawn").Pool(args.workers) as pool:
        rows = []
        for i, row in enumerate(pool.imap(run_one, jobs), 1):
            rows.append(row)
            print(f"[{i}/{len(jobs)}] {row['case']:<34} {row['policy']:<6} seed {row['seed']}: "
                  f"peak {row['peak_force_z']:.1f} N, above F_max {row['time_above_fmax'] * 1e3:.0f} ms, "
                  f"losses {row['contact_losses']}", flush=True)  # fmt: skip
    df = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    old_csv = args.out / "impact.csv"
    if args.merge and old_csv.is_file():
        old = pd.read_csv(old_csv)
        df = pd.concat([old[~old["group"].isin(groups)], df], ignore_index=True)
    tmp = args.out / "impact.csv.tmp"
    df.to_csv(tmp, index=False)
    tmp.replace(old_csv)
    agg = (
        df.groupby(["group", "case", "policy"], sort=False)
        .agg(
            peak_force_z=("peak_force_z", "mean"),
            time_above_fmax=("time_above_fmax", "mean"),
            contact_losses=("contact_losses", "mean"),
            would_stop=("would_stop", "sum"),
            runs=("seed", "count"),
            f_d=("f_d", "mean"),
            preload_needed=("preload_needed", "mean"),
            mean_k_z=("mean_k_z", "mean"),
        )
        .reset_index()
    )
    lines = [
        "| case | policy | peak F_z (N) | time > F_max (ms) | contact losses | estimate stops | F_d (N) "
        "| Lambda_z a_max (N) | mean k_z (N/m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r in agg.iterrows():
        lines.append(
            f"| {r['case']} | {r['policy']} | {r['peak_force_z']:.1f} | {r['time_above_fmax'] * 1e3:.0f} | "
            f"{r['contact_losses']:.1f} | {int(r['would_stop'])}/{int(r['runs'])} | {r['f_d']:.1f} | "
            f"{r['preload_needed']:.1f} | {r['mean_k_z']:.0f} |"
        )
    (args.out / "impact.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    _figure(df, args.out / "impact.png")
    if (df["group"] == "thickness").any():
        _thickness_figure(df, args.out / "impact_thickness.png")
    paper = agg[agg["case"] == "paper shake, sponge"].set_index("policy")
    if paper.empty:
        print("RESULT " + json.dumps({"runs": len(df), "seconds": round(time.perf_counter() - start, 1)}))
        return
    result = {
        "runs": len(df),
        "seconds": round(time.perf_counter() - start, 1),
        "lambda_z": round(float(df["lambda_z"].iloc[0]), 3),
        **{f"peak_{p}": round(float(paper.loc[p, "peak_force_z"]), 2) for p in paper.index},
        **{f"above_fmax_ms_{p}": round(float(paper.loc[p, "time_above_fmax"]) * 1e3, 1) for p in paper.index},
        "preload_needed_paper": round(float(paper["preload_needed"].iloc[0]), 2),
        "f_d_paper": round(float(paper["f_d"].iloc[0]), 2),
    }
    print("RESULT " + json.dumps(result))


def _figure(df: Any, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for label, marker in zip(POLICIES, "osd^", strict=True):
        sub = df[df["policy"] == label]
        if sub.empty:
            continue
        axes[0].scatter(sub["preload_needed"], sub["peak_force_z"], marker=marker, label=label, alpha=0.7)
        sponge = sub[sub["group"] == "sponge"].groupby("case", sort=False)["peak_force_z"].mean()
        axes[1].plot(range(len(sponge)), sponge.to_numpy(), marker=marker, label=label)
        axes[1].set_xticks(range(len(sponge)), [c.replace("paper shake, ", "") for c in sponge.index], rotation=30)
    for ax in axes:
        ax.axhline(60.0, color="k", ls="--", lw=1, label="F_max")
        ax.set_ylabel("peak true F_z (N)")
        ax.grid(alpha=0.3)
    axes[0].set_xlabel("Lambda_z a_max, preload needed to stay on the table (N)")
    axes[0].set_title("peak force vs the shake's inertial demand")
    axes[1].set_title("paper's shake: peak force per sponge")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _thickness_figure(df: Any, path: Path) -> None:
    """Peak true F_z and the estimate's stop (would the safety stop have fired) against the pad's thickness."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sub = df[df["group"] == "thickness"].copy()
    sub["mm"] = (sub["pad_thickness"] * 1000).round().astype(int)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for label, marker in zip(POLICIES, "osd^", strict=True):
        g = sub[sub["policy"] == label].groupby("mm")
        if not len(g):
            continue
        axes[0].plot(g["peak_force_z"].mean().index, g["peak_force_z"].mean().to_numpy(), marker=marker, label=label)
        axes[1].plot(g["would_stop"].mean().index, g["would_stop"].mean().to_numpy(), marker=marker, label=label)
    axes[0].axhline(60.0, color="k", ls="--", lw=1, label="F_max")
    axes[0].set_ylabel("peak true F_z in the shake (N)")
    axes[1].set_ylabel("share of runs the safety stop would end")
    axes[1].set_ylim(-0.05, 1.05)
    for ax in axes:
        ax.set_xlabel("pad thickness (mm)")
        ax.grid(alpha=0.3)
    axes[0].set_title("paper's 2.12 Hz shake: peak force vs thickness")
    axes[1].set_title("safety stop (estimate > F_max) vs thickness")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
