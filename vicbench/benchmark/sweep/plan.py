"""A sweep expanded into episodes: policy and condition variants, a compiled suite, one stable key per episode.

:func:`expand_sweep` turns a :class:`~vicbench.benchmark.sweep.SweepConfig`
into a :class:`SweepPlan`: a plain :class:`~vicbench.benchmark.suite.SuiteConfig`
whose policies are the policy variants and whose conditions are the
condition variants (so the runner, its resume and its tables work
unchanged), and the list of its episodes with their swept values and keys.

An episode's key (:func:`episode_key`) is the SHA-256 of everything that
decides its outcome: the task's fingerprint (policy name and parameters, env
id and ``gym.make`` keyword arguments, seed, decision cap, the content of
the files they name, the vicbench version) and the disturbance program (the
explicit one, or the built-in paper program of the disturbed environment).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from vicbench.benchmark.episode_task import EpisodeTask, suite_tasks
from vicbench.benchmark.suite import PolicySpec, SuiteConfig
from vicbench.benchmark.sweep.config import Axis, SweepConfig, find_disturbance
from vicbench.config_loading import merge_params, params_overrides
from vicbench.errors import ConfigError

__all__ = ["SweepEpisode", "SweepPlan", "Variant", "episode_key", "expand_sweep"]

DISTURBED_ENV_SUFFIX = "TableCleaningDisturbed-v0"


def _blob(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _short_hash(value: Any) -> str:
    return hashlib.sha256(_blob(value).encode()).hexdigest()[:8]


@dataclass(frozen=True)
class Variant:
    """A policy or condition variant.

    Attributes:
        name: its label (policy) or condition name, ``<base>-<hash of values>``, or ``base`` if nothing varies.
        base: the suite's policy label or condition it varies.
        values: swept parameter key -> value.
    """

    name: str
    base: str
    values: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {"name": self.name, "base": self.base, "values": copy.deepcopy(self.values)}


@dataclass(frozen=True)
class SweepEpisode:
    """One episode of the sweep: its task, stable key and swept values."""

    task: EpisodeTask
    key: str
    values: dict[str, Any]


def _implicit_program(env_id: str) -> list[dict[str, Any]] | None:
    if not env_id.endswith(DISTURBED_ENV_SUFFIX):
        return None
    from vicbench.envs.disturbances import paper_disturbances

    out = []
    for d in paper_disturbances():
        item = {"type": d.type, **dataclasses.asdict(d)}
        out.append(json.loads(json.dumps(item)))
    return out


def episode_key(task: EpisodeTask) -> str:
    """SHA-256 (hex) of the task's fingerprint and its disturbance program.

    The fingerprint (:meth:`~vicbench.benchmark.episode_task.EpisodeTask.fingerprint`) covers policy + parameters,
    env id + keyword arguments (an explicit program among them), seed, decision cap, the content of every
    file they name and the vicbench version; the built-in program of the disturbed environment is added here.
    """
    program = task.env_kwargs.get("disturbances")
    payload = {
        "fingerprint": task.fingerprint(),
        "program": program if program is not None else _implicit_program(task.env_id),
    }
    return hashlib.sha256(_blob(payload).encode()).hexdigest()


def _draw_points(axes: list[Axis], group: str, draws: int, seed: int) -> list[dict[str, Any]]:
    if not axes:
        return [{}]
    points = []
    for i in range(draws):
        rng = np.random.default_rng([seed, i, zlib.crc32(group.encode())])
        points.append({a.key: a.distribution.draw(rng) for a in sorted(axes, key=lambda a: a.key) if a.distribution})
    return points


def _grid_points(axes: list[Axis]) -> list[dict[str, Any]]:
    if not axes:
        return [{}]
    keys = [a.key for a in axes]
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(a.values or () for a in axes))]


def _points(sweep: SweepConfig, select: Any, group: str) -> list[dict[str, Any]]:
    grid = [a for a in sweep.grid if select(a)]
    rand = [a for a in sweep.random if select(a)]
    order = [a.key for a in sweep.axes if select(a)]
    out: dict[str, dict[str, Any]] = {}
    for g in _grid_points(grid):
        for r in _draw_points(rand, group, sweep.draws, sweep.random_seed):
            merged = {**g, **r}
            point = {k: merged[k] for k in order}
            out.setdefault(_blob(point), point)  # equal draws are one variant
    return list(out.values())


def _variant(base: str, values: dict[str, Any]) -> Variant:
    return Variant(f"{base}-{_short_hash(values)}" if values else base, base, copy.deepcopy(values))


def _condition_kwargs(sweep: SweepConfig, base: str, values: dict[str, Any]) -> dict[str, Any]:
    kwargs = sweep.suite.kwargs_for(base)
    program: list[dict[str, Any]] | None = None
    for key, value in values.items():
        axis = sweep.axis(key)
        if axis.target == "kwarg":
            kwargs[axis.name] = copy.deepcopy(value)
        elif axis.target == "env":
            kwargs["params"] = merge_params(kwargs.get("params"), {axis.name: copy.deepcopy(value)})
        elif axis.target == "disturbance":
            if program is None:
                given = kwargs.get("disturbances")
                program = copy.deepcopy(list(given)) if isinstance(given, list) else list(sweep.resolved_program())
            index = find_disturbance(program, axis.owner)
            if index is None:
                raise ConfigError(f"{key}: no disturbance {axis.owner!r} in the program of condition {base!r}")
            program[index] = {**program[index], axis.name: copy.deepcopy(value)}
    if program is not None:
        kwargs["disturbances"] = program
    return kwargs


def _check_randomised(sweep: SweepConfig) -> None:
    for cond in sweep.disturbance_conditions:
        params = sweep.suite.kwargs_for(cond).get("params")
        randomised = not dataclasses.is_dataclass(params) and bool(
            params_overrides(params).get("randomize_disturbances")
        )
        for axis in sweep.axes:
            if axis.target == "disturbance" and randomised and not axis.name.endswith("_range"):
                raise ConfigError(
                    f"{axis.key}: condition {cond!r} randomises its disturbances (params.randomize_disturbances), "
                    f"which redraws {axis.name} from its range; set randomize_disturbances: false for it or sweep "
                    f"{axis.name}_range instead"
                )


@dataclass(frozen=True)
class SweepPlan:
    """The expanded sweep.

    Attributes:
        sweep: the sweep.
        suite: the compiled suite (policies = policy variants, conditions = condition variants).
        policies: the policy variants, by suite policy then point.
        conditions: the condition variants, by suite condition then point.
        episodes: every episode in table order.
    """

    sweep: SweepConfig
    suite: SuiteConfig
    policies: tuple[Variant, ...]
    conditions: tuple[Variant, ...]
    episodes: tuple[SweepEpisode, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description (written to ``sweep.json``)."""
        from vicbench import __version__

        return {
            "format": "vicbench.sweep",
            "version": 1,
            "vicbench": __version__,
            "sweep": self.sweep.to_dict(),
            "params": [a.key for a in self.sweep.axes],
            "policies": [v.to_dict() for v in self.policies],
            "conditions": [v.to_dict() for v in self.conditions],
            "episodes": {e.task.key: e.key for e in self.episodes},
        }


def expand_sweep(sweep: SweepConfig) -> SweepPlan:
    """Expand ``sweep`` into its variants, compiled suite and episodes (each with its key)."""
    _check_randomised(sweep)
    suite = sweep.suite
    policy_variants: list[Variant] = []
    specs: list[PolicySpec] = []
    for p in suite.policies:
        for values in _points(sweep, lambda a, label=p.label: a.target == "policy" and a.owner == label, p.label):
            v = _variant(p.label, values)
            params = {**p.params, **{sweep.axis(k).name: copy.deepcopy(x) for k, x in values.items()}}
            policy_variants.append(v)
            specs.append(PolicySpec(p.name, params, label=v.name))
    condition_variants: list[Variant] = []
    env_ids: dict[str, str] = dict(suite.env_ids)
    condition_kwargs: dict[str, dict[str, Any]] = {c: suite.kwargs_for(c) for c in suite.conditions}
    for c in suite.conditions:
        takes_program = c in sweep.disturbance_conditions

        def select(a: Axis, takes_program: bool = takes_program) -> bool:
            return a.target in ("env", "kwarg") or (a.target == "disturbance" and takes_program)

        for values in _points(sweep, select, "env"):
            v = _variant(c, values)
            condition_variants.append(v)
            env_ids[v.name] = suite.env_id(c)
            condition_kwargs[v.name] = _condition_kwargs(sweep, c, values)
    compiled = suite.replace(
        policies=tuple(specs),
        conditions=tuple(v.name for v in condition_variants),
        env_ids=env_ids,
        env_kwargs={},
        condition_kwargs={v.name: condition_kwargs[v.name] for v in condition_variants},
    )
    pol_values = {v.name: v.values for v in policy_variants}
    cond_values = {v.name: v.values for v in condition_variants}
    episodes = tuple(
        SweepEpisode(t, episode_key(t), {**pol_values[t.policy.label], **cond_values[t.condition]})
        for t in suite_tasks(compiled)
    )
    return SweepPlan(sweep, compiled, tuple(policy_variants), tuple(condition_variants), episodes)
