"""The error a misbehaving policy turns into: the runner records it per episode and goes on."""

from __future__ import annotations

from vicbench.errors import VicbenchError

__all__ = ["PolicyError"]


class PolicyError(VicbenchError):
    """A policy raised, or returned an action that is not a finite float array of the action's shape."""
