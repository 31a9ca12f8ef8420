"""Resolving Gymnasium env ids, including ``"module:Namespace/Id-v0"``; vicbench's own are registered on import.

Episodes make their environment here, through ``gym.make``: the benchmark imports no environment module
(``import vicbench`` registered them; see docs/design.md sec. 7)."""

from __future__ import annotations

import importlib
from typing import Any

import gymnasium as gym

from vicbench.errors import ConfigError

__all__ = ["make_env", "resolve_env_id"]


def resolve_env_id(env_id: str) -> gym.envs.registration.EnvSpec:
    """The registered spec of ``env_id``; imports ``module`` first for ``"module:id"`` ids.

    Raises:
        ConfigError: the module cannot be imported or the id is not registered.
    """
    module, sep, name = env_id.rpartition(":")
    if sep:
        try:
            importlib.import_module(module)
        except Exception as exc:
            raise ConfigError(
                f"env id {env_id!r}: cannot import module {module!r} ({type(exc).__name__}: {exc})"
            ) from exc
    else:
        name = env_id
    if name not in gym.registry:
        ours = sorted(k for k in gym.registry if k.startswith("vicbench"))
        raise ConfigError(
            f"env id {env_id!r} is not registered; registered vicbench ids: {', '.join(ours) or '(none)'}"
        )
    return gym.registry[name]


def make_env(env_id: str, **kwargs: Any) -> gym.Env:
    """``gym.make(env_id, **kwargs)`` after :func:`resolve_env_id`."""
    spec = resolve_env_id(env_id)
    return gym.make(spec.id, **kwargs)
