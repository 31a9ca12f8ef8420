"""The ticks on which the table's force leaves the foam law, one episode, tick by tick.

Runs one episode (``--policy``, ``--program`` nominal / disturbed / human, ``--thickness`` mm, ``--seed``, and
``--param key=value`` overrides of the scene) with a hook after every physics step that reads, for the pad's
contact layer (``sponge_skin``): the number of MuJoCo contacts with the table, the layer's vertical velocity (world
frame) and the generalised constraint force on its compression slide. For every contact tick without
``pad_limit`` whose table force is more than ``--tolerance`` N off the law it prints the table force, the law's
force, the gap, ``m a_z`` (the layer's mass times its vertical acceleration, centred difference) and the contact
counts before and after the tick; the summary says how much of the gap the layer's inertia explains and how
many of those ticks change the number of contacts (a corner lifting or landing), and the largest difference
between the table's force and the compression slide's constraint force on them (the force that does not reach
the table through the slide, where the law acts).

    python experiments/foam_gap_ticks.py --policy HS --program nominal --thickness 30 [--seed 0]
        [--param scene.tool.skin_mass=0.005] [--tolerance 5] [--show 20]

Ends with ``RESULT {json}``.
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import mujoco
import numpy as np

import vicbench
from vicbench.policies import make_policy

HUMAN = ("5_human_stop_stroke", "6_human_stop_free")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default="HS")
    ap.add_argument("--program", default="nominal", choices=("nominal", "disturbed", "human"))
    ap.add_argument("--thickness", type=float, default=30.0, help="pad thickness, mm")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--param", action="append", default=[], help="dotted scene parameter override, key=value")
    ap.add_argument("--tolerance", type=float, default=5.0, help="N")
    ap.add_argument("--show", type=int, default=20, help="ticks to print")
    a = ap.parse_args()
    params: dict[str, object] = {"scene.sponge.thickness": a.thickness / 1000.0}
    for item in a.param:
        key, _, value = item.partition("=")
        params[key] = float(value)
    kwargs: dict[str, object] = {}
    if a.program != "nominal":
        params["randomize_disturbances"] = True
    if a.program == "human":
        kwargs["disturbances"] = list(HUMAN)
    env = gym.make(vicbench.ENV_IDS["nominal" if a.program == "nominal" else "disturbed"], params=params, **kwargs)
    plant = env.unwrapped.loop.plant
    model, data = plant.model, plant.data
    skin = model.body("sponge_skin").id
    mass = float(model.body_subtreemass[skin])
    slide = model.jnt_dofadr[model.joint("sponge_compress").id]
    vz: list[float] = []
    ncon: list[int] = []
    constraint: list[float] = []
    buf = np.zeros(6)
    if env.unwrapped.params.decision_every != 1:
        raise RuntimeError("foam_gap_ticks: one tick per step, so that each physics step can be read")
    policy = make_policy(a.policy, env, **({"solver": "exact"} if a.policy == "OS" else {}))
    obs, _ = env.reset(seed=a.seed)
    policy.reset(seed=a.seed)
    done = False
    while not done:  # after each step (one physics step): the layer's velocity, the contacts, its constraint force
        obs, _, term, trunc, _ = env.step(policy.act(obs))
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, skin, buf, 0)
        vz.append(float(buf[5]))
        ncon.append(int(data.ncon))
        constraint.append(float(data.qfrc_constraint[slide]))
        done = term or trunc
    rec = env.unwrapped.episode_record()
    env.close()
    v = np.asarray(vz)
    n = np.asarray(ncon)
    if v.size != rec.steps:
        raise RuntimeError(f"{v.size} physics steps read for {rec.steps} ticks: expected one step per tick")
    inertia = mass * np.gradient(v, float(model.opt.timestep))  # m a_z, N (centred: this tick's step and the next)
    contact = rec.in_contact & ~rec.pad_limit
    gap = rec.force_true[:, 2] - rec.foam_force
    off = np.flatnonzero(contact & (np.abs(gap) > a.tolerance))
    prev = np.r_[n[0], n[:-1]]
    nxt = np.r_[n[1:], n[-1]]
    changes = (n != prev) | (n != nxt)
    print(f"layer mass {mass * 1000:.1f} g; {contact.sum()} contact ticks, {off.size} off by > {a.tolerance} N")
    print("| tick | t (s) | F_z table (N) | law (N) | gap (N) | m a_z (N) | contacts before / at / after |")
    print("|---|---|---|---|---|---|---|")
    for i in off[: a.show]:
        print(
            f"| {i} | {rec.t[i]:.3f} | {rec.force_true[i, 2]:.1f} | {rec.foam_force[i]:.1f} | {gap[i]:+.1f} | "
            f"{inertia[i]:+.1f} | {prev[i]} / {n[i]} / {nxt[i]} |"
        )
    explained = float(np.median(np.abs(inertia[off] + mass * 9.81) / np.abs(gap[off]))) if off.size else float("nan")
    # The slide's axis is the table's normal while the layer lies flat: its constraint force is minus the table's.
    through_slide = float(np.max(np.abs(np.asarray(constraint)[off] + rec.force_true[off, 2]))) if off.size else 0.0
    result = {
        "contact_ticks": int(contact.sum()),
        "ticks_off": int(off.size),
        "worst_gap": float(np.abs(gap[contact]).max()) if contact.any() else 0.0,
        "median_share_explained_by_inertia": round(explained, 3),
        "share_off_with_contact_count_change": round(float(changes[off].mean()), 3) if off.size else float("nan"),
        "layer_mass_kg": mass,
        "max_table_force_not_through_the_slide_n": round(through_slide, 4),
    }
    print("RESULT " + json.dumps(result))


if __name__ == "__main__":
    main()
