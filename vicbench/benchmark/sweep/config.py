"""Sweeps declared in YAML: grids and seeded random draws over policy, env and disturbance parameters.

A sweep file is a suite (every :class:`~vicbench.benchmark.suite.SuiteConfig`
field, over an optional ``base`` suite) plus the parameters to vary::

    name: os-weights
    base: smoke                      # optional: built-in suite name or YAML path giving the defaults
    policies: [{name: OS, params: {solver: exact}}]
    conditions: [nominal, disturbed]
    seeds: 2
    env_kwargs: {max_episode_seconds: 5.0, decision_every: 10}
    grid:                            # every combination of these values
      policy.OS.Q: [800.0, 3200.0]             # policy.<label>.<parameter>
      env.qp.eps: [0.2, 0.4]                   # env.<dotted TableCleaningParams key> (gym.make params=)
      env.scene.sponge: [{mu_static: 0.7, mu_kinetic: 0.4}, {}]   # a preset as a mapping of fields
      disturbance.1_slow_lift.amplitude: [0.08, 0.124]           # disturbance.<name or index>.<field>
      kwarg.decision_every: [10, 20]           # kwarg.<gym.make keyword>
    random:                          # seeded draws, crossed with the grid
      seed: 0
      draws: 3
      params:
        policy.OS.k_max: {uniform: [600.0, 1000.0]}   # also loguniform: [lo, hi], randint: [lo, hi], choice: [...]
    program: null                    # the disturbance program disturbance.* varies (default: the paper's)
    disturbance_conditions: [disturbed]   # conditions the program applies to (default: every one but nominal)
    figure: {metric: force_rmse_z, param: policy.OS.Q}

Policy parameters make policy variants (labels ``<label>-<hash>``),
environment parameters (``env.*``, ``kwarg.*``, ``disturbance.*``) make
condition variants (``<condition>-<hash>``); the hash is of the variant's
values, so a variant keeps its name when the sweep is extended. Random draws
are made separately for each policy and for the environment (draw ``i`` of a
group depends only on ``(seed, i, group)``, so more draws extend the
sweep), and the policy and environment variants are crossed.

:func:`load_sweep` validates everything on load: an unknown key, target,
policy label, parameter, env field, disturbance or distribution raises
:class:`~vicbench.errors.ConfigError` naming the field.
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vicbench.benchmark.suite import SuiteConfig, builtin_sweeps, is_bare_name, load_suite
from vicbench.config_loading import from_mapping
from vicbench.errors import ConfigError
from vicbench.io_atomic import check_json

__all__ = [
    "DISTRIBUTIONS",
    "TARGETS",
    "Axis",
    "Distribution",
    "SweepConfig",
    "SweepFigure",
    "load_sweep",
]

TARGETS: tuple[str, ...] = ("policy", "env", "kwarg", "disturbance")
"""First component of a sweep parameter key."""

DISTRIBUTIONS: tuple[str, ...] = ("uniform", "loguniform", "randint", "choice")
"""Random draw kinds: ``uniform: [lo, hi]``, ``loguniform: [lo, hi]`` (lo > 0), ``randint: [lo, hi]``
(integers, both ends included), ``choice: [v1, v2, ...]``."""

_SWEEP_KEYS = (
    "base",
    "grid",
    "random",
    "program",
    "disturbance_conditions",
    "figure",
)
_KEY_HELP = (
    "policy.<label>.<parameter>, env.<dotted env parameter>, kwarg.<gym.make keyword> or "
    "disturbance.<name or index>.<field>"
)


@dataclass(frozen=True)
class Distribution:
    """A random draw: ``kind`` (one of :data:`DISTRIBUTIONS`) with its ``args``."""

    kind: str
    args: tuple[Any, ...]

    @classmethod
    def from_value(cls, where: str, value: Any) -> Distribution:
        """From ``{uniform: [lo, hi]}`` and the like."""
        if not isinstance(value, Mapping) or len(value) != 1:
            raise ConfigError(
                f"{where}: expected one distribution such as {{uniform: [lo, hi]}}; kinds: {', '.join(DISTRIBUTIONS)}"
            )
        ((kind, args),) = value.items()
        if kind not in DISTRIBUTIONS:
            raise ConfigError(f"{where}: unknown distribution {kind!r}; kinds: {', '.join(DISTRIBUTIONS)}")
        if not isinstance(args, list) or not args:
            raise ConfigError(f"{where}.{kind}: expected a non-empty list, got {args!r}")
        if kind == "choice":
            return cls(kind, tuple(check_json(f"{where}.choice", list(args))))
        if len(args) != 2 or any(isinstance(a, bool) or not isinstance(a, (int, float)) for a in args):
            raise ConfigError(f"{where}.{kind}: expected [low, high] numbers, got {args!r}")
        lo, hi = args
        if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
            raise ConfigError(f"{where}.{kind}: expected finite low < high, got {args!r}")
        if kind == "loguniform" and lo <= 0:
            raise ConfigError(f"{where}.loguniform: low must be > 0, got {lo!r}")
        if kind == "randint" and not (float(lo).is_integer() and float(hi).is_integer()):
            raise ConfigError(f"{where}.randint: expected integer bounds, got {args!r}")
        return cls(kind, (lo, hi))

    def draw(self, rng: np.random.Generator) -> Any:
        """One value (a plain Python number, or an element of the choice)."""
        if self.kind == "uniform":
            return float(rng.uniform(self.args[0], self.args[1]))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.args[0]), math.log(self.args[1]))))
        if self.kind == "randint":
            return int(rng.integers(int(self.args[0]), int(self.args[1]), endpoint=True))
        return copy.deepcopy(self.args[int(rng.integers(len(self.args)))])

    def to_value(self) -> dict[str, Any]:
        """The YAML form."""
        return {self.kind: list(self.args)}


@dataclass(frozen=True)
class Axis:
    """One swept parameter.

    Attributes:
        key: the full key as written (``policy.OS.Q``).
        target: one of :data:`TARGETS`.
        owner: policy label (``policy``), disturbance name or index (``disturbance``), else "".
        name: parameter name, dotted env key, gym.make keyword or disturbance field.
        values: grid values (``None`` for a random axis).
        distribution: the random draw (``None`` for a grid axis).
    """

    key: str
    target: str
    owner: str
    name: str
    values: tuple[Any, ...] | None = None
    distribution: Distribution | None = None

    @property
    def group(self) -> str:
        """Random-draw group: ``policy:<label>`` or ``env``."""
        return f"policy:{self.owner}" if self.target == "policy" else "env"


_KEY_RE = re.compile(r"^[A-Za-z0-9_.+-]+$")


def _parse_key(where: str, key: Any) -> tuple[str, str, str]:
    if not isinstance(key, str):
        raise ConfigError(f"{where}: parameter keys must be strings, got {key!r}")
    if not _KEY_RE.match(key):
        raise ConfigError(
            f"{where}: {key!r}: a parameter key may hold only letters, digits and _ . + - "
            "(it names table columns and figure files)"
        )
    target, _, rest = key.partition(".")
    if target not in TARGETS:
        raise ConfigError(f"{where}.{key}: unknown target {target!r}; expected {_KEY_HELP}")
    if target in ("policy", "disturbance"):
        owner, _, name = rest.partition(".")
        if not owner or not name:
            raise ConfigError(f"{where}.{key}: expected {target}.<{'label' if target == 'policy' else 'name'}>.<...>")
        return target, owner, name
    if not rest:
        raise ConfigError(f"{where}.{key}: expected {target}.<name>")
    return target, "", rest


@dataclass(frozen=True)
class SweepFigure:
    """The sweep's figure: ``metric`` (an episode metric) against the swept parameter ``param``."""

    metric: str
    param: str


def _env_field_check(where: str, dotted: str) -> None:
    """``dotted`` names a field of :class:`~vicbench.envs.params.TableCleaningParams` (nested dataclasses)."""
    from vicbench.envs.params import TableCleaningParams

    node: Any = TableCleaningParams()
    parts = dotted.split(".")
    for i, part in enumerate(parts):
        here = ".".join(parts[: i + 1])
        if not dataclasses.is_dataclass(node):
            raise ConfigError(f"{where}: {'.'.join(parts[:i])!r} has no sub-fields (so no {here!r})")
        fields = sorted(f.name for f in dataclasses.fields(node))
        if part not in fields:
            under = f" under {'.'.join(parts[:i])}" if i else ""
            raise ConfigError(f"{where}: {here!r} is not an env parameter; valid keys{under}: {', '.join(fields)}")
        node = getattr(node, part)


def _policy_param_names(name: str) -> set[str] | None:
    """Keyword parameters the policy ``name`` accepts, or ``None`` when it takes arbitrary ones.

    ``NAME+shield`` takes the parameters of ``NAME``; the built-ins ``RL``, ``RL-residual`` and ``SB3`` those of
    their classes.
    """
    from vicbench.optimize import StiffnessQPParams
    from vicbench.policies import registry
    from vicbench.policies.optimal import OptimalStiffness

    factory: Any = registry.resolve_policy(_base_policy_name(name))
    rl_names = ("RL", "RL-residual", "SB3")
    if any(factory is registry.BUILTIN_POLICIES.get(n) for n in rl_names):
        from vicbench.rl.policy import SB3Policy, TrainedPolicy, TrainedResidualPolicy

        classes = dict(zip(rl_names, (TrainedPolicy, TrainedResidualPolicy, SB3Policy), strict=True))
        factory = next(classes[n] for n in rl_names if factory is registry.BUILTIN_POLICIES.get(n))
    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):
        return None
    names = {p.name for p in sig.parameters.values() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    names.discard("env")
    if any(p.kind == p.VAR_KEYWORD for p in sig.parameters.values()):
        if factory is OptimalStiffness:
            return names | {f.name for f in dataclasses.fields(StiffnessQPParams)}
        return None
    return names


def _base_policy_name(name: str) -> str:
    """``"OS"`` for ``"OS+shield"``: the policy the shield wraps (its parameters are the wrapped policy's)."""
    from vicbench.policies.shield import SHIELD_SUFFIX

    if name.endswith(SHIELD_SUFFIX) and len(name) > len(SHIELD_SUFFIX):
        return name[: -len(SHIELD_SUFFIX)]
    return name


def _load_program(where: str, value: Any) -> tuple[dict[str, Any], ...] | None:
    if value is None:
        return None
    if isinstance(value, str):
        from vicbench.config_loading import load_yaml
        from vicbench.envs.disturbances import MAX_DISTURBANCE_FILE_BYTES

        data = load_yaml(value, max_bytes=MAX_DISTURBANCE_FILE_BYTES)
        if not isinstance(data, Mapping) or not isinstance(data.get("disturbances"), list):
            raise ConfigError(f"{where}: {value!r} has no 'disturbances' list")
        value = data["disturbances"]
    from vicbench.envs.disturbances import check_program_size, disturbance_from_mapping

    if isinstance(value, list):
        check_program_size(len(value), where)
    if not isinstance(value, list) or not all(isinstance(d, Mapping) for d in value):
        raise ConfigError(f"{where}: expected a list of disturbance mappings or a YAML path, got {value!r}")

    out = []
    for i, d in enumerate(value):
        try:
            disturbance_from_mapping(dict(d))
        except ConfigError as exc:
            raise ConfigError(f"{where}[{i}]: {exc}") from None
        out.append(check_json(f"{where}[{i}]", dict(d)))
    return tuple(out)


def paper_program() -> tuple[dict[str, Any], ...]:
    """The shipped paper program (``envs/disturbances_paper.yaml``) as mappings."""
    from vicbench.envs.disturbances import paper_yaml_path

    return _load_program("program", str(paper_yaml_path())) or ()


DISTURBED_ENV_SUFFIX = "TableCleaningDisturbed-v0"
"""Id suffix of the environment whose built-in program is the paper's."""

_NO_FIXED_PROGRAM = ("TableCleaning-v0", "TableCleaningRandom-v0")
"""vicbench's environments without a fixed program: nominal (none) and random (a new one each episode)."""


def _own_program(
    suite: SuiteConfig, condition: str, program: tuple[dict[str, Any], ...] | None, listed: bool
) -> tuple[dict[str, Any], ...] | None:
    given = suite.kwargs_for(condition).get("disturbances")
    if isinstance(given, (list, tuple)):
        paper = {d.get("name"): d for d in paper_program()}  # an entry may name a paper disturbance
        return tuple(
            copy.deepcopy(dict(paper[d])) if isinstance(d, str) and d in paper else copy.deepcopy(dict(d))
            for d in given
            if isinstance(d, Mapping) or (isinstance(d, str) and d in paper)
        )
    if isinstance(given, str):
        if given == "random":
            return None
        return _load_program(f"condition_kwargs.{condition}.disturbances", given)
    if program is not None and listed:
        return copy.deepcopy(program)
    if suite.env_id(condition).rpartition("/")[2].rpartition(":")[2] in _NO_FIXED_PROGRAM:
        return None
    return copy.deepcopy(program) if program is not None else paper_program()


def find_disturbance(program: Sequence[Mapping[str, Any]], owner: str) -> int | None:
    """Index of the disturbance named ``owner`` (or with index ``owner``) in ``program``."""
    for i, d in enumerate(program):
        if d.get("name") == owner:
            return i
    if owner.isdigit() and int(owner) < len(program):
        return int(owner)
    return None


@dataclass(frozen=True)
class SweepConfig:
    """A sweep: the suite it varies and the swept parameters.

    Attributes:
        suite: the base suite (its policies, conditions, seeds, env kwargs).
        grid: grid axes, crossed.
        random: random axes, drawn ``draws`` times per group.
        draws: number of random draws per group.
        random_seed: seed of the draws.
        program: the disturbance program ``disturbance.*`` varies (``None``: the paper's).
        disturbance_conditions: conditions whose program is varied.
        figure: the metric-vs-parameter figure, or ``None``.
        base: the base suite as given ("" if none).
    """

    suite: SuiteConfig
    grid: tuple[Axis, ...] = ()
    random: tuple[Axis, ...] = ()
    draws: int = 1
    random_seed: int = 0
    program: tuple[dict[str, Any], ...] | None = None
    disturbance_conditions: tuple[str, ...] = ()
    figure: SweepFigure | None = None
    base: str = ""

    @property
    def name(self) -> str:
        """The sweep's (suite's) name."""
        return self.suite.name

    @property
    def axes(self) -> tuple[Axis, ...]:
        """Every swept parameter, grid first, in declaration order."""
        return (*self.grid, *self.random)

    def axis(self, key: str) -> Axis:
        """The axis ``key``."""
        for a in self.axes:
            if a.key == key:
                return a
        raise ConfigError(f"param: {key!r} is not swept; swept: {', '.join(a.key for a in self.axes) or '(none)'}")

    def resolved_program(self) -> tuple[dict[str, Any], ...]:
        """The program ``disturbance.*`` varies."""
        return copy.deepcopy(self.program) if self.program is not None else paper_program()

    def program_for(self, condition: str) -> tuple[dict[str, Any], ...] | None:
        """The fixed program ``disturbance.*`` varies in ``condition``; ``None`` when it has none.

        In order: the condition's own ``disturbances`` (a list or a YAML path; ``"random"``: none), the
        sweep's ``program`` for a condition listed in ``disturbance_conditions``; vicbench's nominal and
        random environments have none (the random one draws a new program each episode), so
        ``disturbance.*`` keys never apply to them implicitly; any other environment takes the sweep's
        ``program``, by default the paper's.
        """
        return _own_program(self.suite, condition, self.program, condition in self.disturbance_conditions)

    def replace(self, **changes: Any) -> SweepConfig:
        """A copy with fields replaced."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form accepted by :meth:`from_dict` (the base suite inlined)."""
        out: dict[str, Any] = self.suite.to_dict()
        out["grid"] = {a.key: list(a.values or ()) for a in self.grid}
        if self.random:
            out["random"] = {
                "seed": self.random_seed,
                "draws": self.draws,
                "params": {a.key: a.distribution.to_value() for a in self.random if a.distribution is not None},
            }
        out["program"] = None if self.program is None else [dict(d) for d in self.program]
        out["disturbance_conditions"] = list(self.disturbance_conditions)
        out["figure"] = None if self.figure is None else {"metric": self.figure.metric, "param": self.figure.param}
        return json.loads(json.dumps(out))

    @classmethod
    def from_dict(cls, values: Mapping[str, Any], *, source: str = "sweep") -> SweepConfig:
        """Build and validate from a mapping (parsed YAML); errors name the bad field."""
        if not isinstance(values, Mapping):
            raise ConfigError(f"{source}: expected a mapping at the top level, got {type(values).__name__}")
        try:
            return cls._from_dict(values)
        except ConfigError as exc:
            raise ConfigError(f"{source}: {exc}") from None

    @classmethod
    def _from_dict(cls, values: Mapping[str, Any]) -> SweepConfig:
        suite_fields = [f.name for f in dataclasses.fields(SuiteConfig)]
        unknown = [k for k in values if k not in suite_fields and k not in _SWEEP_KEYS]
        if unknown:
            raise ConfigError(f"unknown key {unknown[0]!r}; valid keys: {', '.join([*suite_fields, *_SWEEP_KEYS])}")
        base = values.get("base") or ""
        if not isinstance(base, str):
            raise ConfigError(f"base: expected a suite name or path, got {base!r}")
        suite_values = load_suite(base).to_dict() if base else {}
        suite_values.update({k: v for k, v in values.items() if k in suite_fields})
        suite_values.setdefault("figures", False)
        suite = from_mapping(SuiteConfig, suite_values, source="suite")
        grid = _grid_axes(values.get("grid"))
        random_axes, draws, seed = _random_axes(values.get("random"))
        keys = [a.key for a in grid]
        both = sorted(set(keys) & {a.key for a in random_axes})
        if both:
            raise ConfigError(f"random.params.{both[0]}: also in grid; sweep each parameter one way")
        program = _load_program("program", values.get("program"))
        dc_value = values.get("disturbance_conditions")
        if dc_value is None:  # the conditions with a fixed program (not nominal, not random)
            dist_conds = tuple(
                c for c in suite.conditions if c != "nominal" and _own_program(suite, c, program, False) is not None
            )
        else:
            if isinstance(dc_value, str) or not isinstance(dc_value, Sequence):
                raise ConfigError(f"disturbance_conditions: expected a list of condition names, got {dc_value!r}")
            dist_conds = tuple(dc_value)
            for c in dist_conds:
                if c not in suite.conditions:
                    raise ConfigError(
                        f"disturbance_conditions: {c!r} is not a condition of the sweep ({', '.join(suite.conditions)})"
                    )
        sweep = cls(suite, grid, random_axes, draws, seed, program, dist_conds, None, base)
        _check_axes(sweep)
        figure = _figure(values.get("figure"), sweep)
        return sweep.replace(figure=figure)


def _grid_axes(value: Any) -> tuple[Axis, ...]:
    if value is None:
        return ()
    if not isinstance(value, Mapping):
        raise ConfigError(f"grid: expected a mapping of parameter -> list of values, got {value!r}")
    out = []
    for key, vals in value.items():
        target, owner, name = _parse_key("grid", key)
        if not isinstance(vals, list) or not vals:
            raise ConfigError(f"grid.{key}: expected a non-empty list of values, got {vals!r}")
        vals = check_json(f"grid.{key}", vals)
        blobs = [json.dumps(v, sort_keys=True) for v in vals]
        if len(set(blobs)) != len(blobs):
            raise ConfigError(f"grid.{key}: duplicate values in {vals!r}")
        out.append(Axis(key, target, owner, name, values=tuple(vals)))
    return tuple(out)


def _random_axes(value: Any) -> tuple[tuple[Axis, ...], int, int]:
    if value is None:
        return (), 1, 0
    if not isinstance(value, Mapping):
        raise ConfigError(f"random: expected a mapping with seed, draws and params, got {value!r}")
    unknown = [k for k in value if k not in ("seed", "draws", "params")]
    if unknown:
        raise ConfigError(f"random: unknown key {unknown[0]!r}; valid keys: seed, draws, params")
    seed, draws = value.get("seed", 0), value.get("draws", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"random.seed: expected an integer >= 0, got {seed!r}")
    if isinstance(draws, bool) or not isinstance(draws, int) or draws < 1:
        raise ConfigError(f"random.draws: expected an integer >= 1, got {draws!r}")
    params = value.get("params")
    if not isinstance(params, Mapping) or not params:
        raise ConfigError(f"random.params: expected a non-empty mapping of parameter -> distribution, got {params!r}")
    out = []
    for key, dist in params.items():
        target, owner, name = _parse_key("random.params", key)
        out.append(Axis(key, target, owner, name, distribution=Distribution.from_value(f"random.params.{key}", dist)))
    return tuple(out), draws, seed


def _axis_values(axis: Axis) -> list[Any]:
    """Values to validate: the grid's, or the ends / choices of a distribution."""
    if axis.values is not None:
        return list(axis.values)
    assert axis.distribution is not None
    d = axis.distribution
    if d.kind == "choice":
        return list(d.args)
    if d.kind == "randint":
        return [int(d.args[0]), int(d.args[1])]
    return [float(d.args[0]), float(d.args[1])]


def _where(axis: Axis) -> str:
    return f"grid.{axis.key}" if axis.values is not None else f"random.params.{axis.key}"


def _check_axes(sweep: SweepConfig) -> None:
    """Targets exist and every value builds a valid config (checked one axis at a time over the base)."""
    from vicbench.config_loading import merge_params, override
    from vicbench.envs.disturbances import disturbance_from_mapping
    from vicbench.envs.params import TableCleaningParams
    from vicbench.optimize import StiffnessQPParams
    from vicbench.policies.optimal import OptimalStiffness

    labels = {p.label: p for p in sweep.suite.policies}
    programs: dict[str, tuple[dict[str, Any], ...]] = {}
    if any(a.target == "disturbance" for a in sweep.axes):
        if not sweep.disturbance_conditions:
            raise ConfigError(
                "disturbance_conditions: disturbance.* parameters are swept but no condition has a fixed "
                "disturbance program to vary (nominal has none, random draws a new one each episode)"
            )
        for cond in sweep.disturbance_conditions:
            own = sweep.program_for(cond)
            if own is None:
                raise ConfigError(
                    f"disturbance_conditions: condition {cond!r} has no fixed disturbance program for "
                    "disturbance.* to vary (the random environment draws a new one each episode); leave it out "
                    "or give it a program"
                )
            programs[cond] = own
    for axis in sweep.axes:
        where = _where(axis)
        if axis.target == "policy":
            if axis.owner not in labels:
                raise ConfigError(f"{where}: no policy labelled {axis.owner!r}; labels: {', '.join(labels)}")
            spec = labels[axis.owner]
            names = _policy_param_names(spec.name)
            if names is not None and axis.name not in names:
                accepted = f"parameters: {', '.join(sorted(names))}" if names else "it takes no parameters"
                raise ConfigError(f"{where}: {spec.name} has no parameter {axis.name!r}; {accepted}")
            qp_fields = {f.name for f in dataclasses.fields(StiffnessQPParams)}
            from vicbench.policies.registry import resolve_policy

            if resolve_policy(_base_policy_name(spec.name)) is OptimalStiffness and axis.name in qp_fields:
                base_qp = {k: v for k, v in spec.params.items() if k in qp_fields}
                for v in _axis_values(axis):
                    try:
                        dataclasses.replace(StiffnessQPParams(), **{**base_qp, axis.name: v})
                    except (ConfigError, TypeError, ValueError) as exc:
                        raise ConfigError(f"{where} = {v!r}: {exc}") from None
        elif axis.target == "kwarg":
            _check_kwarg_axis(sweep, axis, where)
        elif axis.target == "env":
            _env_field_check(where, axis.name)
            for cond in sweep.suite.conditions:
                base = sweep.suite.kwargs_for(cond).get("params")
                for v in _axis_values(axis):
                    try:
                        merged = merge_params(base, {axis.name: v})
                        if not isinstance(merged, TableCleaningParams):
                            override(TableCleaningParams(), merged)
                    except (ConfigError, TypeError, ValueError) as exc:
                        raise ConfigError(f"{where} = {v!r}: {exc}") from None
        elif axis.target == "disturbance":
            for cond, program in programs.items():
                index = find_disturbance(program, axis.owner)
                if index is None:
                    names = [str(d.get("name") or i) for i, d in enumerate(program)]
                    raise ConfigError(
                        f"{where}: no disturbance {axis.owner!r} in the program of condition {cond!r}; "
                        f"names: {', '.join(names)}"
                    )
                for v in _axis_values(axis):
                    try:
                        disturbance_from_mapping({**program[index], axis.name: v})
                    except (ConfigError, TypeError, ValueError) as exc:
                        raise ConfigError(f"{where} = {v!r}: {exc}") from None


_GYM_MAKE_KWARGS = ("max_episode_steps", "disable_env_checker", "order_enforce")
"""``gym.make``'s own keywords (accepted for every env id, passed to Gymnasium)."""


def _vicbench_env_kwargs() -> set[str]:
    """The keyword arguments of vicbench's environment (``condition`` is set by its env id)."""
    from vicbench.envs.interface import ENV_KWARGS

    return set(ENV_KWARGS) | set(_GYM_MAKE_KWARGS)


def _check_kwarg_axis(sweep: SweepConfig, axis: Axis, where: str) -> None:
    """``kwarg.<name>``: a keyword of the conditions' environment, each value valid for it (checked at load).

    For vicbench's environments the name must be one of their keywords and every value is checked as the
    environment checks it (without building one); another environment's keyword must be an identifier.
    """
    from vicbench.benchmark.suite import DEFAULT_ENV_IDS

    if not axis.name.isidentifier():
        raise ConfigError(f"{where}: {axis.name!r} is not a keyword name (gym.make keyword arguments are identifiers)")
    ours = [c for c in sweep.suite.conditions if sweep.suite.env_id(c) in DEFAULT_ENV_IDS.values()]
    if not ours:
        return
    known = _vicbench_env_kwargs()
    if axis.name not in known:
        raise ConfigError(
            f"{where}: {axis.name!r} is not a keyword of vicbench's environments; keywords: {', '.join(sorted(known))}"
        )
    for v in _axis_values(axis):
        try:
            _check_kwarg_value(sweep, ours, axis.name, v)
        except (ConfigError, TypeError, ValueError) as exc:
            raise ConfigError(f"{where} = {v!r}: {exc}") from None


def _check_kwarg_value(sweep: SweepConfig, conditions: list[str], name: str, value: Any) -> None:
    from vicbench.config_loading import merge_params, override
    from vicbench.envs.params import TableCleaningParams, resolve_params

    if name in ("decision_every", "max_episode_seconds"):
        for cond in conditions:
            base = resolve_params(merge_params(None, sweep.suite.kwargs_for(cond).get("params")))
            if value is not None:
                override(base, {name: value})
    elif name == "params":
        for cond in conditions:
            merged = merge_params(sweep.suite.kwargs_for(cond).get("params"), value)
            if not isinstance(merged, TableCleaningParams):
                resolve_params(merged)
    elif name == "disturbances":
        if value is not None and value != "random":
            _load_program("disturbances", value)
    elif name == "reference":
        if value is not None:
            from vicbench.learning import load_model

            if not isinstance(value, str):
                raise ConfigError(f"reference: expected a model file path or null, got {value!r}")
            load_model(value)
    elif name == "render_mode":
        if value not in (None, "rgb_array"):
            raise ConfigError("render_mode: a sweep renders nothing; expected null or 'rgb_array'")
    elif name == "render_size":
        ok = isinstance(value, list) and len(value) == 2
        if not ok or not all(isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 8192 for v in value):
            raise ConfigError(f"render_size: expected [height, width], integers in [1, 8192], got {value!r}")
    elif name == "max_episode_steps":
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise ConfigError(f"max_episode_steps: expected an integer >= 1 or null, got {value!r}")
    elif not isinstance(value, bool):
        raise ConfigError(f"{name}: expected true or false, got {value!r}")


def _figure(value: Any, sweep: SweepConfig) -> SweepFigure | None:
    if value is None:
        return None
    if not isinstance(value, Mapping) or set(value) != {"metric", "param"}:
        raise ConfigError(f"figure: expected {{metric: NAME, param: SWEPT_KEY}}, got {value!r}")
    from vicbench.metrics import METRICS

    numeric = [m.name for m in METRICS if m.kind != "str"]
    if value["metric"] not in numeric:
        raise ConfigError(f"figure.metric: {value['metric']!r} is not a numeric metric; metrics: {', '.join(numeric)}")
    try:
        sweep.axis(value["param"])
    except ConfigError as exc:
        raise ConfigError(f"figure.{exc}") from None
    return SweepFigure(str(value["metric"]), str(value["param"]))


def load_sweep(path_or_name: str | Path) -> SweepConfig:
    """Load and validate a sweep: a built-in name (``"os_weights"``, see ``vicbench list``) or a YAML file.

    As for suites, a bare name (no suffix, no ``/``) is a built-in first (``./os_weights`` means the file).
    The file is read by :func:`~vicbench.config_loading.load_yaml` (a key given twice, non-UTF-8 text, alias
    bombs are named errors); an empty file is an error, not "the defaults".
    """
    from vicbench.config_loading import load_yaml

    builtins = builtin_sweeps()
    path = Path(path_or_name)
    if is_bare_name(path_or_name) and (str(path_or_name) in builtins or not path.exists()):
        if str(path_or_name) not in builtins:
            raise ConfigError(
                f"sweep: no built-in sweep {str(path_or_name)!r} and no such file; "
                f"built-ins: {', '.join(builtins) or '(none)'}"
            )
        path = builtins[str(path_or_name)]
    if not path.is_file():
        raise ConfigError(f"sweep: file {str(path)!r} not found (built-ins: {', '.join(builtins) or '(none)'})")
    values = load_yaml(path, f"sweep {str(path)!r}")
    if values is None or values == {}:
        raise ConfigError(
            f"sweep {str(path)!r}: the file is empty; give at least 'policies', 'conditions', 'seeds' and a "
            "'grid' or 'random' (see configs/sweeps/)"
        )
    return SweepConfig.from_dict(values, source=str(path))
