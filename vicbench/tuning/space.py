"""The search space: a policy's declared tunable parameters, the subset searched, and the params mapping built.

A policy declares what may be tuned with the attribute
:data:`~vicbench.policies.protocol.TUNABLE_ATTRIBUTE` (``tunable_parameters``) on its factory: a sequence of
:class:`~vicbench.policies.protocol.TunableParameter` (or mappings of their fields), or a callable returning one.
:func:`compose_params` turns sampled values into the keyword mapping the factory accepts (the mapping a suite's
``policies: [{name: ..., params: <mapping>}]`` takes unchanged).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from vicbench.errors import ConfigError
from vicbench.io_atomic import to_jsonable
from vicbench.policies.protocol import TUNABLE_ATTRIBUTE, TunableParameter
from vicbench.policies.registry import _split_shield, resolve_policy

__all__ = ["SearchSpace", "compose_params", "declared_parameters", "params_digest", "search_space"]


def declared_parameters(policy: str) -> tuple[TunableParameter, ...]:
    """The tunable parameters the factory of ``policy`` declares (``NAME+shield``: those of ``NAME``).

    Raises:
        ConfigError: the policy does not resolve, declares nothing, or its declaration is malformed
            (duplicate names, a vector with a missing index or two parameters on one element).
    """
    base, _shield = _split_shield(policy)
    factory = resolve_policy(base)
    declared = getattr(factory, TUNABLE_ATTRIBUTE, None)
    if declared is None:
        raise ConfigError(
            f"--policy: {policy!r} declares no tunable parameters; give its factory a {TUNABLE_ATTRIBUTE!r} "
            "attribute (a list of vicbench.policies.TunableParameter), see docs/tuning.md"
        )
    if callable(declared):
        declared = declared()
    if isinstance(declared, (str, Mapping)) or not isinstance(declared, Sequence) or not declared:
        raise ConfigError(
            f"--policy: {policy!r}: {TUNABLE_ATTRIBUTE} must be a non-empty list of TunableParameter, got {declared!r}"
        )
    params = tuple(TunableParameter.from_value(v) for v in declared)
    names = [p.name for p in params]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"--policy: {policy!r} declares the tunable parameter(s) {dup} more than once")
    by_key: dict[str, list[TunableParameter]] = {}
    for p in params:
        by_key.setdefault(p.key, []).append(p)
    for key, group in by_key.items():
        indexed = [p for p in group if p.index is not None]
        if not indexed:
            if len(group) > 1:
                raise ConfigError(f"--policy: {policy!r}: parameters {[p.name for p in group]} all set {key!r}")
            continue
        if len(indexed) != len(group):
            raise ConfigError(f"--policy: {policy!r}: {key!r} is declared both as a scalar and as a vector")
        idx = sorted(p.index for p in indexed if p.index is not None)
        if idx != list(range(len(idx))):
            raise ConfigError(
                f"--policy: {policy!r}: the elements of {key!r} must be declared once each for indices "
                f"0..{len(idx) - 1}, got indices {idx}"
            )
    return params


@dataclass(frozen=True)
class SearchSpace:
    """The declared parameters of a policy and the names searched.

    Attributes:
        policy: the policy name.
        declared: every parameter the policy declares.
        tuned: the names searched, in declaration order.
    """

    policy: str
    declared: tuple[TunableParameter, ...]
    tuned: tuple[str, ...]

    @property
    def parameters(self) -> tuple[TunableParameter, ...]:
        """The searched parameters, in declaration order."""
        return tuple(p for p in self.declared if p.name in self.tuned)

    def defaults(self) -> dict[str, float] | None:
        """The policy's own value of every searched parameter (the baseline trial), or ``None`` if one has none."""
        out: dict[str, float] = {}
        for p in self.parameters:
            if p.default is None:
                return None
            out[p.name] = p.default
        return out

    def to_list(self) -> list[dict[str, Any]]:
        """The searched parameters as JSON (what a study folder records)."""
        return [p.to_dict() for p in self.parameters]


def search_space(policy: str, names: Sequence[str] | None = None) -> SearchSpace:
    """The search space of ``policy``: ``names`` (default: its parameters with ``tuned_by_default``).

    Raises:
        ConfigError: an unknown or repeated name (listing the declared ones), or an empty selection.
    """
    declared = declared_parameters(policy)
    known = [p.name for p in declared]
    if names is None:
        chosen = [p.name for p in declared if p.tuned_by_default]
    else:
        chosen = list(names)
        unknown = [n for n in chosen if n not in known]
        if unknown:
            raise ConfigError(f"--params: unknown parameter(s) {unknown} for {policy!r}; declared: {', '.join(known)}")
        dup = sorted({n for n in chosen if chosen.count(n) > 1})
        if dup:
            raise ConfigError(f"--params: parameter(s) {dup} named more than once")
    if not chosen:
        raise ConfigError(f"--params: no parameter selected for {policy!r}; declared: {', '.join(known)}")
    return SearchSpace(policy, declared, tuple(n for n in known if n in chosen))


def compose_params(space: SearchSpace, values: Mapping[str, float], base: Mapping[str, Any] | None = None) -> dict:
    """The factory's keyword mapping: ``base`` with every searched value put at its ``key`` (and ``index``).

    A vector key is written whole (a list) when one of its elements is searched, the other elements at their
    declared defaults; parameters not searched are left out (the policy's own values apply).

    Raises:
        ConfigError: ``values`` misses a searched parameter or holds one that is not searched.
    """
    missing = [n for n in space.tuned if n not in values]
    extra = sorted(n for n in values if n not in space.tuned)
    if missing or extra:
        raise ConfigError(f"tune: values for {sorted(values)} do not match the searched parameters {list(space.tuned)}")
    out: dict[str, Any] = dict(base or {})
    tuned_keys = {p.key for p in space.parameters}
    for key in tuned_keys:
        group = [p for p in space.declared if p.key == key]
        if group[0].index is None:
            out[key] = float(values[group[0].name])
            continue
        vec = [0.0] * len(group)
        for p in group:
            assert p.index is not None and p.default is not None
            vec[p.index] = float(values[p.name]) if p.name in values else p.default
        out[key] = vec
    return {k: out[k] for k in sorted(out)}


def params_digest(params: Mapping[str, Any]) -> str:
    """12 hex digits naming a parameter mapping (the run folder of a trial or of a held-out policy)."""
    return hashlib.sha256(json.dumps(to_jsonable(dict(params)), sort_keys=True).encode()).hexdigest()[:12]
