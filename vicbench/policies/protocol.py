"""What a stiffness policy is: the protocol the benchmark runner drives, and a small base class."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Observation", "StiffnessPolicy", "StiffnessPolicyBase"]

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
