"""A stress test of the pad's contact layer: press into the table and drag, as ``tests/test_plant.py`` does.

The closed loop (no environment, no reference) presses the pad with stiffness ``k`` toward a target 5 cm below
the table for 1.5 s, then drags the target along -x at 0.1 m/s for 3 s; over the last 2 s it reports the table's
normal force (mean, std), the foam law's largest force, the largest gap between them on contact ticks without
``pad_limit`` (as the metric ``foam_law_gap``), the ticks more than 5 N off and the histogram of MuJoCo's contact
count. ``--param key=value`` overrides a field of :class:`~vicbench.robot.scene_params.SceneParams` (dotted, e.g.
``tool.skin_mass=0.005``, ``sponge.contact_dampratio=3``). A layer that is unstable shows a law force far above
the table's (the holder has run through a layer that left the table).

    python experiments/layer_drag.py [--k 1000,200] [--param tool.skin_mass=0.005]

Ends with ``RESULT {json}``.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from vicbench.closed_loop import ClosedLoop
from vicbench.config_loading import override
from vicbench.robot.scene_params import SceneParams


def drag(scene: SceneParams, k: float, ticks: int = 3000) -> dict[str, object]:
    loop = ClosedLoop(scene)
    plant = loop.plant
    x0, r0 = loop.tcp_pose()
    kk = np.full(3, k)
    x_d = np.array([x0[0] + 0.3, x0[1], plant.table_height - 0.05])  # ends 6 cm inside the edge
    for _ in range(1500):
        loop.tick(x_d, r0, kk)
    fz, law, ncon = np.empty(ticks), np.empty(ticks), np.empty(ticks, dtype=int)
    limit = np.zeros(ticks, dtype=bool)
    for i in range(ticks):
        x_d = x_d + np.array([-1e-4, 0.0, 0.0])
        loop.tick(x_d, r0, kk)
        fz[i] = plant.contact_force()[2]
        law[i] = plant.foam.force
        ncon[i] = plant.data.ncon
        limit[i] = plant.pad_limit()
    fz, law, ncon, limit = fz[1000:], law[1000:], ncon[1000:], limit[1000:]
    gap = np.abs(fz - law)[(ncon > 0) & ~limit]  # as the metric foam_law_gap: contact ticks without pad_limit
    return {
        "k": k,
        "fz_mean": round(float(fz.mean()), 2),
        "fz_std": round(float(fz.std()), 2),
        "law_max": round(float(law.max()), 1),
        "gap_max": round(float(gap.max()), 1) if gap.size else 0.0,
        "ticks_off": int((gap > 5.0).sum()),
        "contacts": np.bincount(ncon, minlength=5).tolist(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k", default="1000,200", help="stiffnesses, N/m")
    ap.add_argument("--param", action="append", default=[], help="SceneParams override, dotted key=value")
    a = ap.parse_args()
    overrides = {}
    for item in a.param:
        key, _, value = item.partition("=")
        overrides[key] = float(value)
    scene = override(SceneParams(), overrides)
    rows = [drag(scene, float(k)) for k in a.k.split(",")]
    print(
        "| k (N/m) | F_z mean (N) | F_z std (N) | law max (N) | worst gap (N) | ticks > 5 N "
        "| ticks at 0, 1, ... contacts |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['k']:.0f} | {r['fz_mean']} | {r['fz_std']} | {r['law_max']} | {r['gap_max']} | {r['ticks_off']} | "
            f"{r['contacts']} |"
        )
    print("RESULT " + json.dumps({"overrides": overrides, "rows": rows}))


if __name__ == "__main__":
    main()
