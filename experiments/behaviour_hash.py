"""Hashes of what the benchmark produces, to show a refactoring changes no behaviour.

For LS, HS, OS x nominal, disturbed (seed 0, 4 s episodes) it hashes every observation and reward of
the episode, every array of its record and its metrics; then it runs a small suite (the same 6
episodes, one worker) and hashes its summary and episode tables without the wall-clock columns
(``wall_s``, ``ticks_per_s`` and their ``_mean``/``_std``).

Usage (from the repository root)::

    PYTHONPATH=$PWD python experiments/behaviour_hash.py --out runs/behaviour_hash.json
    PYTHONPATH=$PWD python experiments/behaviour_hash.py --check runs/behaviour_hash.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import vicbench  # noqa: F401  (registers the environments)
from vicbench.benchmark import load_suite, run_suite
from vicbench.episode_record import ARRAY_FIELDS
from vicbench.metrics import compute_metrics
from vicbench.policies import make_policy

POLICIES: dict[str, dict[str, Any]] = {"LS": {}, "HS": {}, "OS": {"solver": "exact"}}
CONDITIONS: dict[str, tuple[str, dict[str, Any]]] = {
    "nominal": ("vicbench/TableCleaning-v0", {}),
    "disturbed": ("vicbench/TableCleaningDisturbed-v0", {"params": {"randomize_disturbances": True}}),
}
ENV_KWARGS: dict[str, Any] = {"max_episode_seconds": 4.0, "decision_every": 10}
WALL_CLOCK = ("wall_s", "ticks_per_s")


def _feed(h: Any, value: Any) -> None:
    if isinstance(value, dict):
        for k in sorted(value):
            h.update(str(k).encode())
            _feed(h, value[k])
    elif isinstance(value, list | tuple):
        for v in value:
            _feed(h, v)
    else:
        a = np.asarray(value)
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(np.ascontiguousarray(a).tobytes() if a.dtype != object else repr(value).encode())


def _digest(value: Any) -> str:
    h = hashlib.sha256()
    _feed(h, value)
    return h.hexdigest()[:16]


def episode_hashes(policy: str, condition: str) -> dict[str, str]:
    """Hashes of one episode's observations, rewards, record arrays (one per array) and metrics."""
    env_id, kwargs = CONDITIONS[condition]
    env = gym.make(env_id, **ENV_KWARGS, **kwargs)
    pol = make_policy(policy, env, **POLICIES[policy])
    obs, _ = env.reset(seed=0)
    pol.reset(seed=0)
    observations, rewards = [obs], []
    while True:
        obs, reward, terminated, truncated, _ = env.step(pol.act(obs))
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    record = env.unwrapped.episode_record()
    metrics = compute_metrics(record)
    env.close()
    out = {"observations": _digest(observations), "rewards": _digest(rewards), "metrics": _digest(metrics)}
    for name in ARRAY_FIELDS:
        out[f"record.{name}"] = _digest(getattr(record, name))
    out["record.windows"] = _digest([repr(w) for w in record.disturbance_windows])
    return out


def suite_hashes() -> dict[str, str]:
    """Hashes of a small suite's summary and episode tables (wall-clock columns dropped)."""
    import pandas as pd

    spec = {
        "name": "hash",
        "policies": ["LS", "HS", {"name": "OS", "params": POLICIES["OS"]}],
        "conditions": list(CONDITIONS),
        "seeds": 1,
        "env_kwargs": ENV_KWARGS,
        "condition_kwargs": {"disturbed": CONDITIONS["disturbed"][1]},
        "figures": False,
        "workers": 1,
    }
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "hash.yaml").write_text(yaml.safe_dump(spec))
        suite = load_suite(Path(tmp) / "hash.yaml")
        run_suite(suite, Path(tmp) / "run", progress=False)
        out = {}
        for table in ("summary.csv", "episodes.csv"):
            df = pd.read_csv(Path(tmp) / "run" / table)
            timing = [c for c in df.columns if c in WALL_CLOCK or c.startswith(tuple(f"{w}_" for w in WALL_CLOCK))]
            df = df.drop(columns=timing)
            out[f"suite.{table}"] = hashlib.sha256(df.to_csv(index=False).encode()).hexdigest()[:16]
    return out


def all_hashes() -> dict[str, str]:
    out: dict[str, str] = {}
    for policy in POLICIES:
        for condition in CONDITIONS:
            for key, value in episode_hashes(policy, condition).items():
                out[f"{policy}/{condition}/{key}"] = value
    out.update(suite_hashes())
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--out", type=Path, help="write the hashes to this JSON file")
    group.add_argument("--check", type=Path, help="compare with the hashes in this JSON file")
    args = parser.parse_args(argv)
    hashes = all_hashes()
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(hashes, indent=1, sort_keys=True) + "\n")
        print(f"{len(hashes)} hashes written to {args.out}")
        return 0
    baseline = json.loads(args.check.read_text())
    diff = sorted(k for k in baseline.keys() | hashes.keys() if baseline.get(k) != hashes.get(k))
    for k in diff:
        print(f"DIFFERS {k}: {baseline.get(k)} -> {hashes.get(k)}")
    print(f"{len(hashes)} hashes, {len(diff)} differ")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
