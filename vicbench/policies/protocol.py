"""What a stiffness policy is: the protocol the benchmark runner drives, and a small base class."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from vicbench.errors import ConfigError

__all__ = ["TUNABLE_ATTRIBUTE", "Observation", "StiffnessPolicy", "StiffnessPolicyBase", "TunableParameter"]

Observation = Mapping[str, np.ndarray]
"""One observation of the table-cleaning environments (a dict of float64 arrays, see the env docs)."""


@runtime_checkable
class StiffnessPolicy(Protocol):
    """Maps an observation to the translational stiffness ``k`` [N/m], shape (3,).

    The runner calls :meth:`reset` once per episode, right after ``env.reset``
    (with the episode's seed), then :meth:`act` at every decision. Any object
    with these two methods is a policy; plug-ins are built as
    ``factory(env, **params)`` (see :func:`~vicbench.policies.registry.make_policy`).
    """

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (clear any internal state; seed any randomness with ``seed``)."""
        ...

    def act(self, obs: Observation) -> np.ndarray:
        """Stiffness for the next decision period, float64 array of shape (3,) [N/m]."""
        ...


class StiffnessPolicyBase(ABC):
    """Convenience base for policies: a ``name``, a no-op :meth:`reset` and optional episode statistics.

    Subclasses implement :meth:`act`. :meth:`episode_stats` (optional for any
    policy) returns numbers the runner stores as ``policy_<key>`` columns of the
    episode row.
    """

    name: str = "policy"

    def reset(self, seed: int | None = None) -> None:  # noqa: B027 - deliberately a no-op default
        """Start a new episode; stateless policies need nothing."""

    @abstractmethod
    def act(self, obs: Observation) -> np.ndarray:
        """Stiffness for the next decision period, shape (3,) [N/m]."""

    def episode_stats(self) -> dict[str, Any]:
        """Per-episode numbers reported by the runner as ``policy_<key>`` columns (none by default)."""
        return {}


TUNABLE_ATTRIBUTE: str = "tunable_parameters"
"""Attribute of a policy factory (class or function) declaring its tunable parameters for ``vicbench tune``:
a sequence of :class:`TunableParameter` (or of mappings with its fields), or a callable returning one."""


@dataclass(frozen=True)
class TunableParameter:
    """One numeric policy parameter that ``vicbench tune`` may search, declared by the policy.

    The tuner samples a float in ``[low, high]`` (uniformly in ``log(value)`` when ``log``) and passes it to
    the policy factory as ``params[key]`` (``key`` defaults to ``name``), or, with ``index``, as element
    ``index`` of the list ``params[key]``, whose other elements are the ``default`` of the parameters declared
    for the same ``key`` (every index of a vector must be declared, each with a default).

    Attributes:
        name: the search-space name (``trials.csv`` column; ``--params`` selects by it), e.g. ``"Q_z"``.
        low: smallest value, finite; > 0 when ``log``.
        high: largest value, finite, > ``low``.
        log: sample on a log scale (weights, gains) instead of a linear one.
        key: the factory parameter it sets (default: ``name``).
        index: element of the list ``params[key]`` (``None``: a scalar parameter).
        default: the policy's own value (the baseline trial; required with ``index``), within ``[low, high]``.
        tuned_by_default: searched unless ``--params`` names another set (``False``: only when asked).
        description: one line for the docs and ``--help``.
    """

    name: str
    low: float
    high: float
    log: bool = False
    key: str = ""
    index: int | None = None
    default: float | None = None
    tuned_by_default: bool = True
    description: str = ""

    def __post_init__(self) -> None:
        where = f"tunable parameter {self.name!r}"
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ConfigError(f"tunable parameter: name must be an identifier, got {self.name!r}")
        for field_name in ("low", "high"):
            value = getattr(self, field_name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"{where}: {field_name} must be a finite number, got {value!r}")
            object.__setattr__(self, field_name, float(value))
        if not self.high > self.low:
            raise ConfigError(f"{where}: high ({self.high}) must be > low ({self.low})")
        if not isinstance(self.log, bool):
            raise ConfigError(f"{where}: log must be true or false, got {self.log!r}")
        if self.log and self.low <= 0.0:
            raise ConfigError(f"{where}: a log-scale range needs low > 0, got low = {self.low}")
        key = self.key or self.name
        if not isinstance(key, str) or not key.isidentifier():
            raise ConfigError(f"{where}: key must be an identifier, got {self.key!r}")
        object.__setattr__(self, "key", key)
        if self.index is not None and (
            isinstance(self.index, bool) or not isinstance(self.index, int) or self.index < 0
        ):
            raise ConfigError(f"{where}: index must be an integer >= 0 or None, got {self.index!r}")
        if self.default is not None:
            d = self.default
            if isinstance(d, bool) or not isinstance(d, (int, float)) or not self.low <= d <= self.high:
                raise ConfigError(f"{where}: default must be a number in [{self.low}, {self.high}], got {d!r}")
            object.__setattr__(self, "default", float(d))
        elif self.index is not None:
            raise ConfigError(f"{where}: a vector element (index {self.index}) needs a default")
        if not isinstance(self.tuned_by_default, bool):
            raise ConfigError(f"{where}: tuned_by_default must be true or false, got {self.tuned_by_default!r}")
        if not isinstance(self.description, str):
            raise ConfigError(f"{where}: description must be a string")

    @classmethod
    def from_value(cls, value: Any) -> TunableParameter:
        """A :class:`TunableParameter` as is, or one built from a mapping of its fields (unknown keys rejected)."""
        if isinstance(value, cls):
            return value
        if isinstance(value, Mapping):
            known = set(cls.__dataclass_fields__)
            unknown = sorted(str(k) for k in value if k not in known)
            if unknown:
                raise ConfigError(f"tunable parameter: unknown field(s) {unknown}; fields: {sorted(known)}")
            try:
                return cls(**dict(value))
            except TypeError as exc:
                raise ConfigError(f"tunable parameter: {exc} (fields: {sorted(known)})") from None
        raise ConfigError(f"tunable parameter: expected a TunableParameter or a mapping, got {type(value).__name__}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form accepted by :meth:`from_value`."""
        return {
            "name": self.name,
            "low": self.low,
            "high": self.high,
            "log": self.log,
            "key": self.key,
            "index": self.index,
            "default": self.default,
            "tuned_by_default": self.tuned_by_default,
            "description": self.description,
        }
