"""Draw the README's teaser figure: the true z force of LS, HS and OS against the learned F_d.

Usage (after ``vicbench run --seeds 1 --out runs/teaser``)::

    python experiments/plot_teaser.py --run runs/teaser --out docs/figures/teaser.png

Reads the episode records ``episodes/<policy>__<condition>__<seed>.npz`` of a run folder (one condition,
one seed) and plots the sponge-table contact force along z (``force_true``) of each policy with the
reference ``ref_force`` over the first ``--seconds`` of the episode, strokes shaded.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from vicbench.cleaning_task import is_contact_phase
from vicbench.episode_record import EpisodeRecord

POLICIES = ("LS", "HS", "OS")
COLORS = {"LS": "tab:blue", "HS": "tab:red", "OS": "tab:green"}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="run folder of `vicbench run`")
    parser.add_argument("--out", type=Path, required=True, help="PNG to write")
    parser.add_argument("--condition", default="nominal")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seconds", type=float, default=22.0, help="time span drawn from the start")
    args = parser.parse_args(argv)

    fig, ax = plt.subplots(figsize=(8.0, 3.5), constrained_layout=True)
    ref_drawn = False
    for name in POLICIES:
        path = args.run / "episodes" / f"{name}__{args.condition}__{args.seed}.npz"
        if not path.is_file():
            raise SystemExit(f"plot_teaser: no episode record {path} (run `vicbench run` with LS, HS and OS first)")
        rec = EpisodeRecord.load(path)
        keep = rec.t <= args.seconds
        t = rec.t[keep]
        if not ref_drawn:
            contact = np.array([is_contact_phase(int(p)) for p in rec.phase[keep]])
            ax.fill_between(t, 0, 1, where=contact, color="0.92", transform=ax.get_xaxis_transform(), lw=0)
            ax.plot(t, rec.ref_force[keep, 2], color="k", lw=1.6, ls="--", label="learned $F_{d,z}$")
            ref_drawn = True
        ax.plot(t, rec.force_true[keep, 2], color=COLORS[name], lw=0.9, label=f"{name}: true $F_z$")
    ax.set_xlabel("time [s] (strokes shaded)")
    ax.set_ylabel("z force [N]")
    ax.set_xlim(0.0, args.seconds)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=4, fontsize=8, frameon=False)
    ax.set_title(f"Wiping the table, {args.condition} task, seed {args.seed}", fontsize=10)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    tmp.replace(args.out)
    print(f"plot_teaser: wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
