"""The benchmark suite: which policies, conditions and seeds to run, loaded from YAML.

A suite file (``configs/suites/default.yaml``)::

    name: default
    policies:                    # names, import paths or {name, params, label}
      - LS
      - HS
      - name: OS
        params: {solver: exact}
    conditions: [nominal, disturbed]
    seeds: 3                     # 0, 1, 2; or an explicit list [0, 7, 42]
    env_kwargs: {}               # passed to gym.make for every condition
    condition_kwargs: {}         # per condition, merged over env_kwargs (params key by key)
    env_ids: {}                  # condition -> env id, merged over DEFAULT_ENV_IDS
    workers: 1

Every mapping rejects unknown keys with a :class:`~vicbench.errors.ConfigError`
naming the key and the valid ones.
"""

from __future__ import annotations

import copy
import dataclasses
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vicbench.config_loading import from_mapping, load_yaml, merge_env_kwargs, parsed
from vicbench.envs.interface import env_ids
from vicbench.errors import ConfigError
from vicbench.io_atomic import check_json
from vicbench.policies.registry import policy_label
from vicbench.validation import check_count

__all__ = [
    "DEFAULT_ENV_IDS",
    "MAX_EPISODES",
    "MAX_SEED",
    "MAX_SEEDS",
    "START_METHODS",
    "PolicySpec",
    "SuiteConfig",
    "builtin_suite_path",
    "builtin_suites",
    "check_label",
    "load_suite",
]

DEFAULT_ENV_IDS: dict[str, str] = env_ids()
"""Condition name -> Gymnasium env id; a suite's ``env_ids`` adds or overrides entries."""

START_METHODS: tuple[str, ...] = ("spawn", "forkserver")
"""Multiprocessing start methods accepted for ``workers > 1`` (no ``fork``: unsafe with threads and MuJoCo)."""

MAX_SEEDS: int = 100_000
"""Most seeds a suite may list (``seeds: N`` included): the task list is built up front."""

MAX_SEED: int = 2**63 - 1
"""Largest seed (an int64 in the CSV tables)."""

MAX_EPISODES: int = 20_000
"""Default cap on the episodes of one suite or sweep (field ``max_episodes``, ``--max-episodes``): the
episode list is counted before it is built, so a typo'd grid or ``draws: 1000000000`` is refused at once
instead of filling the memory. Raise it in the file or on the command line for a deliberately large study."""

_LABEL_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")


def _json_mapping(where: str, value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__} {value!r}")
    for k in value:
        if not isinstance(k, str):
            raise ConfigError(f"{where}: keys must be strings, got {k!r}")
    return check_json(where, dict(value))


def check_label(where: str, label: str) -> str:
    """``label`` if it is a safe file-name part (letters, digits, ``_ . + -``, no ``__``), else ``ConfigError``."""
    if not isinstance(label, str) or len(label) > 100 or not _LABEL_RE.fullmatch(label) or "__" in label:
        raise ConfigError(
            f"{where}: {label!r} is not a valid label (letters, digits and _ . + -, starting with a letter or "
            "digit, no '__')"
        )
    return label


@dataclass(frozen=True)
class PolicySpec:
    """One policy of the suite.

    Attributes:
        name: built-in name, import path ``pkg.mod:Class`` or entry-point name.
        params: keyword arguments of the policy factory (JSON-compatible).
        label: name used in tables, figures and file names; default the name
            (the class name for an import path).
    """

    name: str
    params: dict[str, Any] = field(default_factory=dict)
    label: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigError(f"policies: name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "params", _json_mapping(f"policies[{self.name}].params", self.params))
        label = self.label or policy_label(self.name)
        object.__setattr__(self, "label", check_label(f"policies[{self.name}].label", label))

    @classmethod
    def from_value(cls, value: Any) -> PolicySpec:
        """From a name string or a mapping ``{name, params, label}``."""
        if isinstance(value, str):
            return cls(value)
        if isinstance(value, Mapping):
            if "name" not in value:
                raise ConfigError(f"policies[]: missing key 'name' in {dict(value)!r}")
            fields = {**value, "params": value.get("params") or {}, "label": value.get("label") or ""}
            return from_mapping(cls, fields, "policies[]")
        raise ConfigError(f"policies[]: expected a name or a mapping, got {type(value).__name__} {value!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form accepted by :meth:`from_value`."""
        return {"name": self.name, "params": copy.deepcopy(self.params), "label": self.label}


def _seeds(value: Any) -> tuple[int, ...]:
    if isinstance(value, bool):
        raise ConfigError(f"seeds: expected an integer N >= 1 or a list of integers, got {value!r}")
    if isinstance(value, int):
        if not 1 <= value <= MAX_SEEDS:
            raise ConfigError(f"seeds: N = {value} must be >= 1 and <= {MAX_SEEDS} (the allowed range)")
        return tuple(range(value))
    if isinstance(value, Sequence) and not isinstance(value, str):
        if len(value) > MAX_SEEDS:
            raise ConfigError(f"seeds: {len(value)} seeds is more than the allowed {MAX_SEEDS}")
        seeds = tuple(value)
        if not seeds:
            raise ConfigError("seeds: the list is empty")
        for s in seeds:
            if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= MAX_SEED:
                raise ConfigError(f"seeds: every seed must be an integer >= 0 and <= 2**63 - 1, got {s!r}")
        if len(set(seeds)) != len(seeds):
            raise ConfigError(f"seeds: duplicate seeds in {list(seeds)}")
        return seeds
    raise ConfigError(f"seeds: expected an integer N >= 1 or a list of integers, got {value!r}")


def _policy_specs(value: Any) -> tuple[PolicySpec, ...]:
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise ConfigError(f"policies: expected a list, got {value!r}")
    return tuple(PolicySpec.from_value(p) for p in value)


def _positive_int(name: str, value: Any, *, optional: bool = False) -> int | None:
    if value is None and optional:
        return None
    return check_count(name, value)


@dataclass(frozen=True)
class SuiteConfig:
    """A benchmark suite: policies x conditions x seeds, and how to run them.

    Attributes:
        name: suite name (shown in reports).
        description: free text.
        policies: the policies, labels unique.
        conditions: condition names, each a key of :attr:`resolved_env_ids`.
        seeds: episode seeds (``env.reset(seed=...)`` and ``policy.reset(seed=...)``).
        env_kwargs: ``gym.make`` keyword arguments for every condition
            (e.g. ``max_episode_seconds``, ``decision_every``).
        condition_kwargs: per condition, keyword arguments merged over ``env_kwargs`` (``params`` key by key).
        env_ids: condition -> env id, merged over :data:`DEFAULT_ENV_IDS`
            (``"module:Namespace/Id-v0"`` imports ``module`` first, as ``gym.make`` does).
        workers: local worker processes (1 = in-process).
        start_method: one of :data:`START_METHODS`, kept for compatibility: every worker is a fresh
            interpreter (see :mod:`vicbench.worker_pool`), as with ``spawn``.
        max_decisions: safety cap on decisions per episode (``None``: until the env ends it).
        figures: render the figures after the run.
        max_episodes: most episodes the suite (or a sweep over it) may expand to (:data:`MAX_EPISODES`);
            counted before anything is built.
    """

    name: str = "suite"
    description: str = ""
    policies: tuple[PolicySpec, ...] = parsed(_policy_specs, (PolicySpec("LS"), PolicySpec("HS"), PolicySpec("OS")))
    conditions: tuple[str, ...] = ("nominal", "disturbed")
    seeds: tuple[int, ...] = parsed(_seeds, (0, 1, 2))
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    condition_kwargs: dict[str, dict[str, Any]] = field(default_factory=dict)
    env_ids: dict[str, str] = field(default_factory=dict)
    workers: int = 1
    start_method: str = "spawn"
    max_decisions: int | None = None
    figures: bool = True
    max_episodes: int = MAX_EPISODES

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"name: expected a non-empty string, got {self.name!r}")
        if not isinstance(self.description, str):
            raise ConfigError(f"description: expected a string, got {self.description!r}")
        policies = tuple(p if isinstance(p, PolicySpec) else PolicySpec.from_value(p) for p in self.policies)
        if not policies:
            raise ConfigError("policies: the list is empty")
        labels = [p.label for p in policies]
        dup = sorted({lab for lab in labels if labels.count(lab) > 1})
        if dup:
            raise ConfigError(f"policies: duplicate label(s) {dup}; give each entry a distinct 'label'")
        object.__setattr__(self, "policies", policies)
        env_ids = _json_mapping("env_ids", self.env_ids)
        for cond, env_id in env_ids.items():
            check_label(f"env_ids[{cond}]", cond)
            if not isinstance(env_id, str) or not env_id:
                raise ConfigError(f"env_ids[{cond}]: expected an env id string, got {env_id!r}")
        object.__setattr__(self, "env_ids", env_ids)
        known = self.resolved_env_ids
        if isinstance(self.conditions, str) or not isinstance(self.conditions, Sequence):
            raise ConfigError(f"conditions: expected a list of condition names, got {self.conditions!r}")
        conditions = tuple(self.conditions)
        if not conditions:
            raise ConfigError("conditions: the list is empty")
        for c in conditions:
            if c not in known:
                raise ConfigError(f"conditions: unknown condition {c!r}; known: {', '.join(known)} (add it to env_ids)")
        if len(set(conditions)) != len(conditions):
            raise ConfigError(f"conditions: duplicate conditions in {list(conditions)}")
        object.__setattr__(self, "conditions", conditions)
        object.__setattr__(self, "seeds", _seeds(list(self.seeds) if isinstance(self.seeds, tuple) else self.seeds))
        object.__setattr__(self, "env_kwargs", _json_mapping("env_kwargs", self.env_kwargs))
        ck = _json_mapping("condition_kwargs", self.condition_kwargs)
        for cond, kw in ck.items():
            if cond not in known:
                raise ConfigError(f"condition_kwargs: unknown condition {cond!r}; known: {', '.join(known)}")
            ck[cond] = _json_mapping(f"condition_kwargs[{cond}]", kw)
        object.__setattr__(self, "condition_kwargs", ck)
        _positive_int("workers", self.workers)
        if self.start_method not in START_METHODS:
            raise ConfigError(f"start_method: {self.start_method!r} is not one of {', '.join(START_METHODS)}")
        _positive_int("max_decisions", self.max_decisions, optional=True)
        if not isinstance(self.figures, bool):
            raise ConfigError(f"figures: expected a bool (true or false), got {self.figures!r}")
        _positive_int("max_episodes", self.max_episodes)

    @property
    def resolved_env_ids(self) -> dict[str, str]:
        """:data:`DEFAULT_ENV_IDS` updated with :attr:`env_ids`."""
        return {**DEFAULT_ENV_IDS, **self.env_ids}

    def env_id(self, condition: str) -> str:
        """Env id of ``condition``."""
        return self.resolved_env_ids[condition]

    def kwargs_for(self, condition: str) -> dict[str, Any]:
        """``gym.make`` keyword arguments of ``condition`` (a fresh dict): its ``condition_kwargs`` merged over
        ``env_kwargs``, ``params`` key by key (:func:`vicbench.config_loading.merge_env_kwargs`)."""
        return merge_env_kwargs(self.env_kwargs, self.condition_kwargs.get(condition, {}))

    def with_env_kwargs(self, extra: Mapping[str, Any]) -> SuiteConfig:
        """A copy where ``extra`` (a user's keyword arguments for every condition, e.g. ``--env-kwarg``) wins over
        both ``env_kwargs`` and every condition's ``condition_kwargs``, ``params`` merged key by key."""
        ck = {
            c: merge_env_kwargs(kw, {k: v for k, v in extra.items() if k in kw})
            for c, kw in self.condition_kwargs.items()
        }
        return self.replace(env_kwargs=merge_env_kwargs(self.env_kwargs, extra), condition_kwargs=ck)

    def policy(self, label: str) -> PolicySpec:
        """The policy with ``label``."""
        for p in self.policies:
            if p.label == label:
                return p
        raise ConfigError(f"policy: no policy labelled {label!r}; labels: {', '.join(p.label for p in self.policies)}")

    def replace(self, **changes: Any) -> SuiteConfig:
        """A copy with fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """JSON/YAML-able form, read back by :func:`~vicbench.config_loading.from_mapping`."""
        return {
            "name": self.name,
            "description": self.description,
            "policies": [p.to_dict() for p in self.policies],
            "conditions": list(self.conditions),
            "seeds": list(self.seeds),
            "env_kwargs": copy.deepcopy(self.env_kwargs),
            "condition_kwargs": copy.deepcopy(self.condition_kwargs),
            "env_ids": dict(self.env_ids),
            "workers": self.workers,
            "start_method": self.start_method,
            "max_decisions": self.max_decisions,
            "figures": self.figures,
            "max_episodes": self.max_episodes,
        }

    @property
    def episode_count(self) -> int:
        """Policies x conditions x seeds, without building a task."""
        return len(self.policies) * len(self.conditions) * len(self.seeds)

    def check_episode_count(self, count: int | None = None, what: str = "suite") -> None:
        """Refuse ``count`` episodes (default :attr:`episode_count`) above :attr:`max_episodes`."""
        n = self.episode_count if count is None else count
        if n > self.max_episodes:
            raise ConfigError(
                f"max_episodes: the {what} has {n} episodes, more than max_episodes = {self.max_episodes}; "
                "nothing was built or written. Shrink it, or raise max_episodes (in the file or with "
                "--max-episodes N) if you mean to run that many"
            )


def builtin_suites() -> dict[str, Path]:
    """Suites shipped with the package (``vicbench/configs/suites/*.yaml``), by name."""
    from importlib.resources import files

    root = Path(str(files("vicbench.configs"))) / "suites"
    return {p.stem: p for p in sorted(root.glob("*.yaml"))}


def builtin_sweeps() -> dict[str, Path]:
    """Sweeps shipped with the package (``vicbench/configs/sweeps/*.yaml``), by name."""
    from importlib.resources import files

    root = Path(str(files("vicbench.configs"))) / "sweeps"
    return {p.stem: p for p in sorted(root.glob("*.yaml"))}


def is_bare_name(path_or_name: str | Path) -> bool:
    """A name (no suffix, no folder): ``"default"``, not ``"./default"`` or ``"x.yaml"``."""
    text = str(path_or_name)
    return isinstance(path_or_name, str) and Path(text).suffix == "" and "/" not in text and "\\" not in text


def changed_from_builtin(suite: SuiteConfig) -> list[str]:
    """Fields (other than the result-neutral ones) in which ``suite`` differs from the built-in suite of its name.

    Empty when there is no built-in of that name. ``vicbench run --seeds 1`` runs the ``default`` suite with
    one field changed; the report's title says so.
    """
    path = builtin_suites().get(suite.name)
    if path is None:
        return []
    builtin = load_suite(path).to_dict()
    neutral = {"workers", "start_method", "figures", "description"}
    return [k for k, v in suite.to_dict().items() if k not in neutral and builtin.get(k) != v]


def builtin_suite_path(name: str) -> Path:
    """Path of the shipped suite ``name``."""
    suites = builtin_suites()
    if name not in suites:
        raise ConfigError(f"suite: no built-in suite {name!r}; built-ins: {', '.join(suites) or '(none)'}")
    return suites[name]


def load_suite(path_or_name: str | Path) -> SuiteConfig:
    """Load a built-in suite by name (``"default"``, ``"smoke"``), or a suite from a YAML file.

    A bare name (no suffix, no ``/``) is a built-in name first: a file or folder called
    ``default`` in the working directory does not shadow the built-in suite (write
    ``./default`` to mean the file). An empty file is an error, not "the defaults".
    """
    path = Path(path_or_name)
    bare = isinstance(path_or_name, str) and path.suffix == "" and "/" not in path_or_name and "\\" not in path_or_name
    if bare and (path_or_name in builtin_suites() or not path.exists()):
        path = builtin_suite_path(path_or_name)
    if not path.is_file():
        raise ConfigError(f"suite: file {str(path)!r} not found (built-ins: {', '.join(builtin_suites())})")
    values = load_yaml(path, f"suite {str(path)!r}")
    if values is None:
        raise ConfigError(
            f"suite {str(path)!r}: the file is empty; give at least 'policies', 'conditions' and 'seeds' "
            "(see the built-in 'default' suite)"
        )
    return from_mapping(SuiteConfig, values, source=str(path))
