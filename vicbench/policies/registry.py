"""Finding and building policies by name: built-ins, import paths and entry points.

A policy name resolves, in this order, to a factory ``factory(env, **params)``:

1. a built-in: ``"LS"``, ``"HS"``, ``"OS"``, ``"constant"``, ``"SB3"``, ``"RL"``, ``"RL-residual"``
   (:data:`BUILTIN_POLICIES`,
   each an entry-point string ``"module:Attr"`` resolved on use by the import-path loader below, the way
   Gymnasium's registry resolves ``entry_point``: this module imports none of them, so the RL policies in
   :mod:`vicbench.rl` sit above it, not below);
2. an import path ``"pkg.mod:Attr"`` (``Attr`` may be dotted), found from the working directory first
   as ``python -m`` would (the working directory is put first on ``sys.path`` when it is not on it), or a
   file path ``"path/to/file.py:Attr"``;
3. an entry point named so in the group :data:`ENTRY_POINT_GROUP`
   (``vicbench.policies``) of an installed distribution, e.g. in its
   ``pyproject.toml``::

       [project.entry-points."vicbench.policies"]
       MyPolicy = "mypkg.policies:MyPolicy"

Anything else raises :class:`~vicbench.errors.ConfigError` listing the
built-ins and the entry points found.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

from vicbench.errors import ConfigError, PolicyError
from vicbench.policies.protocol import StiffnessPolicy

__all__ = [
    "BUILTIN_POLICIES",
    "ENTRY_POINT_GROUP",
    "SB3_PICKLE_WARNING",
    "PolicyFactory",
    "available_policies",
    "entry_point_policies",
    "make_policy",
    "policy_label",
    "resolve_policy",
]

PolicyFactory = Callable[..., StiffnessPolicy]
"""``factory(env, **params) -> StiffnessPolicy`` (a policy class or a function)."""


SB3_PICKLE_WARNING: str = (
    "a stable-baselines3 model file is a zip of pickles: loading it runs code stored in the file, "
    "so load only model files you trust"
)
"""Said in every error of the ``SB3`` policy (and in docs/policies.md)."""


BUILTIN_POLICIES: dict[str, str] = {
    "LS": "vicbench.policies.constant:LowStiffness",
    "HS": "vicbench.policies.constant:HighStiffness",
    "OS": "vicbench.policies.optimal:OptimalStiffness",
    "constant": "vicbench.policies.constant:ConstantStiffness",
    "SB3": "vicbench.rl.policy:load_sb3_policy",
    "RL": "vicbench.rl.policy:TrainedPolicy",
    "RL-residual": "vicbench.rl.policy:TrainedResidualPolicy",
}
"""Built-in policies by name: entry-point strings ``"module:Attr"`` (imported when the name is first resolved)."""

ENTRY_POINT_GROUP: str = "vicbench.policies"
"""Entry-point group scanned for plug-in policies."""


def entry_point_policies() -> dict[str, importlib.metadata.EntryPoint]:
    """Entry points of the group :data:`ENTRY_POINT_GROUP`, by name (first one wins on duplicates)."""
    found: dict[str, importlib.metadata.EntryPoint] = {}
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        found.setdefault(ep.name, ep)
    return found


def available_policies() -> list[str]:
    """Built-in names followed by the entry-point names (sorted); import paths are accepted too."""
    eps = sorted(n for n in entry_point_policies() if n not in BUILTIN_POLICIES)
    return [*BUILTIN_POLICIES, *eps]


def _is_import_path(name: str) -> bool:
    module, sep, attr = name.rpartition(":")
    return bool(sep and module and attr)


def _load_module(name: str, module: str) -> Any:
    if module.endswith(".py") or "/" in module or "\\" in module:
        path = Path(module).expanduser().resolve()
        if not path.is_file():
            raise ConfigError(f"policy {name!r}: file {str(path)!r} not found")
        mod_name = "vicbench_policy_" + hashlib.sha1(str(path).encode()).hexdigest()[:12]
        if mod_name in sys.modules:
            return sys.modules[mod_name]
        spec = importlib.util.spec_from_file_location(mod_name, path)
        if spec is None or spec.loader is None:
            raise ConfigError(f"policy {name!r}: cannot load {str(path)!r} as a Python module")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[mod_name] = mod
        try:
            spec.loader.exec_module(mod)
        except Exception as exc:
            del sys.modules[mod_name]
            raise ConfigError(f"policy {name!r}: importing {str(path)!r} failed ({type(exc).__name__}: {exc})") from exc
        return mod
    if module.partition(".")[0] != "vicbench":  # a user's module (the built-ins are vicbench's own)
        _working_directory_on_path()
    try:
        return importlib.import_module(module)
    except Exception as exc:
        raise ConfigError(f"policy {name!r}: cannot import module {module!r} ({type(exc).__name__}: {exc})") from exc


def _working_directory_on_path() -> None:
    """Put the working directory first on ``sys.path`` unless it is on it already, as ``python -m`` does.

    A console script (``vicbench``) starts with its ``bin`` folder on the path, not the working directory,
    so ``mypkg.mod:Cls`` next to the user would not import. Worker processes and local Ray workers start
    with the driver's ``sys.path``, so they find the module too.
    """
    cwd = os.getcwd()
    if not any(os.path.realpath(p or cwd) == os.path.realpath(cwd) for p in sys.path):
        sys.path.insert(0, cwd)
        importlib.invalidate_caches()


def _from_import_path(name: str, path: str | None = None) -> PolicyFactory:
    """The callable at import path ``path`` (default ``name``); errors name the policy ``name``."""
    module, _, attr = (name if path is None else path).rpartition(":")
    obj: Any = _load_module(name, module)
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ConfigError(f"policy {name!r}: module {module!r} has no attribute {attr!r}") from None
    if not callable(obj):
        raise ConfigError(f"policy {name!r}: {attr!r} is not callable (expected a class or factory(env, **params))")
    return cast(PolicyFactory, obj)


def _unknown(name: object) -> ConfigError:
    builtins = ", ".join(repr(n) for n in BUILTIN_POLICIES)
    eps = ", ".join(repr(n) for n in sorted(entry_point_policies())) or "(none)"
    return ConfigError(
        f"policy: unknown policy {name!r}; built-ins: {builtins}; entry points ({ENTRY_POINT_GROUP}): {eps}; "
        "or an import path 'pkg.module:ClassName' / 'path/to/file.py:ClassName'"
    )


def _split_shield_mode(name: str) -> tuple[str, str]:
    """``("RL", "+shield")`` for ``"RL+shield"``, ``("RL", "+shield-lower")`` for ``"RL+shield-lower"``.

    Any other name: ``(name, "")``.
    """
    from vicbench.policies.shield import SHIELD_SUFFIX
    from vicbench.policies.shield_lower import SHIELD_LOWER_SUFFIX

    for suffix in (SHIELD_SUFFIX, SHIELD_LOWER_SUFFIX):
        if isinstance(name, str) and name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)], suffix
    return name, ""


def _split_shield(name: str) -> tuple[str, bool]:
    """``("RL", True)`` for ``"RL+shield"`` (or ``"RL+shield-lower"``): the base name and whether it is shielded."""
    base, suffix = _split_shield_mode(name)
    return base, bool(suffix)


def resolve_policy(name: str) -> PolicyFactory:
    """The factory named by ``name`` (built-in, import path or entry point), without building it.

    ``NAME+shield`` resolves ``NAME`` and wraps what it builds in
    :func:`vicbench.policies.shield.shielded`; ``NAME+shield-lower`` in the lower-only shield
    :func:`vicbench.policies.shield_lower.shielded_lower`.

    Raises:
        ConfigError: unknown name (listing built-ins and entry points), or an
            import path that cannot be imported.
    """
    if not isinstance(name, str) or not name:
        raise _unknown(name)
    base, suffix = _split_shield_mode(name)
    if suffix:
        inner = resolve_policy(base)

        def shielded_factory(env: Any, **params: Any) -> StiffnessPolicy:
            from vicbench.policies.shield import SHIELD_SUFFIX, shielded
            from vicbench.policies.shield_lower import shielded_lower

            wrap = shielded if suffix == SHIELD_SUFFIX else shielded_lower
            return wrap(inner(env, **params), env)

        return shielded_factory
    if name in BUILTIN_POLICIES:
        return _from_import_path(name, BUILTIN_POLICIES[name])
    if _is_import_path(name):
        return _from_import_path(name)
    ep = entry_point_policies().get(name)
    if ep is None:
        raise _unknown(name)
    try:
        obj = ep.load()
    except Exception as exc:
        raise ConfigError(
            f"policy {name!r}: loading entry point {ep.value!r} failed ({type(exc).__name__}: {exc})"
        ) from exc
    if not callable(obj):
        raise ConfigError(f"policy {name!r}: entry point {ep.value!r} is not callable")
    return cast(PolicyFactory, obj)


def make_policy(name_or_path: str, env: Any, **params: Any) -> StiffnessPolicy:
    """Build the policy ``name_or_path`` for ``env`` as ``factory(env, **params)``.

    Raises:
        ConfigError: unknown name, bad import path, or bad parameters of a
            built-in policy.
        PolicyError: a plug-in factory raised or built an object without
            ``reset`` and ``act`` methods.
    """
    factory = resolve_policy(name_or_path)
    builtin = _split_shield(name_or_path)[0] in BUILTIN_POLICIES
    try:
        policy = factory(env, **params)
    except ConfigError:
        raise
    except TypeError as exc:
        if builtin:
            raise ConfigError(f"policy {name_or_path!r}: bad parameters {sorted(params)} ({exc})") from exc
        raise PolicyError(f"policy {name_or_path!r}: construction failed (TypeError: {exc})") from exc
    except Exception as exc:
        raise PolicyError(f"policy {name_or_path!r}: construction failed ({type(exc).__name__}: {exc})") from exc
    if not (callable(getattr(policy, "act", None)) and callable(getattr(policy, "reset", None))):
        raise PolicyError(
            f"policy {name_or_path!r}: built a {type(policy).__name__} without callable reset(seed) and act(obs)"
        )
    return policy


def policy_label(name: str) -> str:
    """Default display label of a policy name: built-in/entry-point names as is, the attribute of an import path."""
    base, suffix = _split_shield_mode(name)
    if _is_import_path(base):
        base = base.rpartition(":")[2].rpartition(".")[2]
    return base + suffix
