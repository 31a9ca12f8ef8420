"""Registry of stiffness-QP solvers, keyed by an explicit string.

Built-in names:

* ``"exact"`` - :class:`~vicbench.optimize.exact_solver.ExactSolver` (N = 1, fast, exact).
* ``"qpsolvers"`` - :class:`~vicbench.optimize.qpsolvers_solver.QpsolversSolver`
  with Clarabel; ``"qpsolvers:<backend>"`` picks another installed backend
  (e.g. ``"qpsolvers:osqp"``). Options are passed as keyword arguments.

Plugins add factories with :func:`register_solver`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from vicbench.errors import ConfigError
from vicbench.optimize.exact_solver import ExactSolver
from vicbench.optimize.interface import StiffnessSolver
from vicbench.optimize.params import StiffnessQPParams
from vicbench.optimize.qpsolvers_solver import INSTALL_HINT, QpsolversSolver, installed_backends
from vicbench.optimize.result import StiffnessQPResult

__all__ = ["SolverFactory", "available_solvers", "make_solver", "register_solver", "solve_stiffness_qp"]

SolverFactory = Callable[..., StiffnessSolver]
"""``factory(params, **options) -> StiffnessSolver``."""

_REGISTRY: dict[str, SolverFactory] = {"exact": ExactSolver, "qpsolvers": QpsolversSolver}
_LOCK = threading.Lock()
_CACHE: dict[tuple[str, StiffnessQPParams], StiffnessSolver] = {}


def available_solvers() -> list[str]:
    """Registered solver names (``"qpsolvers:<backend>"`` is also accepted for each installed backend)."""
    return sorted(_REGISTRY)


def register_solver(name: str, factory: SolverFactory, *, overwrite: bool = False) -> None:
    """Register ``factory(params, **options)`` under ``name`` (no ``":"`` allowed).

    Raises:
        ConfigError: empty/invalid name, or name taken and not ``overwrite``.
    """
    if not isinstance(name, str) or not name or ":" in name:
        raise ConfigError(f"name: solver name must be a non-empty string without ':', got {name!r}")
    with _LOCK:
        if name in _REGISTRY and not overwrite:
            raise ConfigError(f"name: solver {name!r} is already registered (pass overwrite=True to replace it)")
        _REGISTRY[name] = factory
        for key in [key for key in _CACHE if key[0] == name]:
            del _CACHE[key]


def _unknown(name: object) -> ConfigError:
    valid = ", ".join(repr(n) for n in available_solvers())
    backends = ", ".join(installed_backends()) or "(none)"
    return ConfigError(
        f"solver: unknown stiffness QP solver {name!r}; valid names: {valid}, or 'qpsolvers:<backend>' "
        f"with an installed backend ({backends}); {INSTALL_HINT}"
    )


def make_solver(name: str = "exact", params: StiffnessQPParams | None = None, **options: Any) -> StiffnessSolver:
    """Build the solver registered under ``name`` for ``params`` (paper defaults if ``None``).

    Raises:
        ConfigError: unknown name (the message lists the valid names and how to
            install more qpsolvers backends) or unknown backend.
    """
    if not isinstance(name, str):
        raise _unknown(name)
    base, sep, backend = name.partition(":")
    p = StiffnessQPParams() if params is None else params
    if sep:
        if base != "qpsolvers" or not backend:
            raise _unknown(name)
        return QpsolversSolver(p, backend=backend, **options)
    factory = _REGISTRY.get(name)
    if factory is None:
        raise _unknown(name)
    return factory(p, **options)


def solve_stiffness_qp(
    e: Any,
    xd: Any,
    F_d: Any,
    k_prev: Any,
    T_prev: float,
    dt: float,
    params: StiffnessQPParams | None = None,
    *,
    solver: str = "exact",
) -> StiffnessQPResult:
    """One-call N = 1 solve: ``make_solver(solver, params).solve(...)`` with the solver cached per (name, params).

    Args:
        e: pose error ``x - x_d`` [m]; xd: velocity [m/s]; F_d: desired force [N];
        k_prev: previous stiffness [N/m] (3 values each); T_prev: tank energy [J];
        dt: control period [s]; params: QP parameters (paper defaults if ``None``);
        solver: registry name.
    """
    p = StiffnessQPParams() if params is None else params
    key = (solver, p)
    s = _CACHE.get(key)
    if s is None:
        s = make_solver(solver, p)
        with _LOCK:
            _CACHE[key] = s
    return s.solve(e, xd, F_d, k_prev, T_prev, dt)
