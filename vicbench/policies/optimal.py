"""OS: the paper's optimised stiffness, the QP of eq. (17) with the energy-tank constraint, per decision.

The action is a pure function of the observation (GMR's reference is already
in it): with ``e = obs["pos_error"]``, ``xd = obs["vel"]``,
``F_d = obs["ref_force"]``, ``k_prev = obs["stiffness_prev"]``,
``T_prev = obs["tank_energy"][0]`` and ``dt = env.unwrapped.control_dt``,

.. math::

    k = \\arg\\min_{k_{min} \\le k \\le k_{max}} \\tfrac12 \\|F_{ext}(k) - F_d\\|_Q^2 + \\tfrac12 \\|k - k_{min}\\|_R^2
    \\quad \\text{s.t.} \\quad |F_{ext}(k)| \\le F_{max}, \\; T_{prev} + dt\\, \\dot T(k) \\ge \\varepsilon

solved by :func:`vicbench.optimize.make_solver` (``"exact"`` by default,
``"qpsolvers"`` / ``"qpsolvers:<backend>"`` as the reference) with the
parameters of ``env.unwrapped.params.qp``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from vicbench.errors import ConfigError
from vicbench.optimize import DampingModel, SolveStatus, StiffnessQPParams, StiffnessQPResult, make_solver
from vicbench.policies.env_access import control_dt, qp_params
from vicbench.policies.impact_guard import ImpactGuard, cartesian_inertia_z
from vicbench.policies.protocol import Observation, StiffnessPolicyBase, TunableParameter

__all__ = ["OS_TUNABLE_PARAMETERS", "OptimalStiffness"]

_PAPER = StiffnessQPParams()
_OPTIMAL = SolveStatus.OPTIMAL


def _os_tunables() -> tuple[TunableParameter, ...]:
    out: list[TunableParameter] = []
    for key, values, what in (
        ("Q", _PAPER.Q, "force-tracking weight"),
        ("R", _PAPER.R, "stiffness-regularisation weight"),
    ):
        for j, axis in enumerate("xyz"):
            v = values[j]
            out.append(
                TunableParameter(
                    f"{key}_{axis}",
                    v / 10.0,
                    v * 10.0,
                    log=True,
                    key=key,
                    index=j,
                    default=v,
                    description=f"{what} along {axis} (diagonal of {key}), paper {v:g}",
                )
            )
    out.append(
        TunableParameter(
            "eps",
            0.1,
            0.45,
            key="eps",
            default=_PAPER.eps,
            tuned_by_default=False,
            description=f"the QP's tank floor [J], paper {_PAPER.eps:g} (the env's own floor is not tuned)",
        )
    )
    for j, axis in enumerate("xyz"):
        k = _PAPER.k_min[j]
        out.append(
            TunableParameter(
                f"k_min_{axis}",
                k,
                600.0,
                key="k_min",
                index=j,
                default=k,
                tuned_by_default=False,
                description=f"the QP's lower stiffness bound along {axis} [N/m], paper {k:g}",
            )
        )
    return tuple(out)


OS_TUNABLE_PARAMETERS: tuple[TunableParameter, ...] = _os_tunables()
"""What ``vicbench tune`` searches for OS: the diagonals of Q and R on a log scale, one decade either side of the
paper's values (3200 and 1); on request (``--params``) the QP's tank floor ``eps`` in [0.1, 0.45] J and ``k_min``
per axis in [200, 600] N/m. The QP's solution depends on Q_j / R_j and the relative weights across axes only
(scaling all six by one factor leaves it unchanged)."""


DAMPING_MODELS = tuple(m.value for m in DampingModel)
"""Where the QP's damping comes from (see :class:`OptimalStiffness` and :class:`~vicbench.optimize.DampingModel`)."""


class OptimalStiffness(StiffnessPolicyBase):
    """OS: stiffness from the N = 1 stiffness QP with the tank constraint.

    Args:
        env: the environment; supplies ``params.qp`` and ``control_dt``.
        solver: solver registry name (``"exact"``, ``"qpsolvers"``, ``"qpsolvers:<backend>"``).
        solver_options: keyword options of the solver factory.
        damping: the damping in the QP's interaction model and tank row: ``"eq16"`` (the paper,
            ``d = 2 zeta sqrt(k_prev)``, unit mass) or ``"applied"`` (the full translational damping matrix
            the controller applied last tick: the QP's damping term is ``obs["damping_force_prev"]`` =
            ``D_prev xd``, so its tank row stores ``xd^T D_prev xd``). Pair ``"applied"`` with the
            environment's ``tank_damping="applied"``, whose tank uses the same quadratic form.
        impact_aware: add the labelled impact-aware extension (:mod:`vicbench.policies.impact_guard`):
            contact state from the force estimate and the Cartesian inertia in the F_max row, along z.
            ``False`` (default) is the paper's OS, unchanged.
        impact_options: keyword options of :class:`~vicbench.policies.impact_guard.ImpactGuard`
            (``inertia``, ``contact_force``, ``force_margin``, ``accel_time_constant``); ``inertia``
            defaults to the environment's ``Lambda_z`` at the start pose.
        **qp_overrides: fields of :class:`~vicbench.optimize.StiffnessQPParams`
            replacing the environment's values (ablations, e.g. ``Q=1000``).
    """

    name = "OS"
    tunable_parameters = OS_TUNABLE_PARAMETERS

    def __init__(
        self,
        env: Any,
        *,
        solver: str = "exact",
        solver_options: Mapping[str, Any] | None = None,
        damping: DampingModel | str = DampingModel.EQ16,
        impact_aware: bool = False,
        impact_options: Mapping[str, Any] | None = None,
        **qp_overrides: Any,
    ) -> None:
        self.damping = DampingModel.parse(damping, "OS: damping")
        params = qp_params(env)
        if qp_overrides:
            known = {f.name for f in dataclasses.fields(StiffnessQPParams)}
            unknown = sorted(set(qp_overrides) - known)
            if unknown:
                raise ConfigError(
                    f"OS: unknown parameter(s) {unknown}; expected solver, solver_options or {sorted(known)}"
                )
            params = dataclasses.replace(params, **qp_overrides)
        self.params: StiffnessQPParams = params
        self.dt: float = control_dt(env)
        self.solver = make_solver(solver, params, **dict(solver_options or {}))
        self.last_result: StiffnessQPResult | None = None
        self._counts = {"decisions": 0, "tank_active": 0, "tank_depleted": 0, "infeasible": 0}
        if not isinstance(impact_aware, bool):
            raise ConfigError(f"OS.impact_aware: expected true or false, got {impact_aware!r}")
        if impact_options is not None and not impact_aware:
            raise ConfigError("OS.impact_options: only used with impact_aware=True")
        self.guard: ImpactGuard | None = None
        if impact_aware:
            opts = dict(impact_options or {})
            inertia = opts.pop("inertia", None)
            if inertia is None:
                inertia = cartesian_inertia_z(env)
            try:
                self.guard = ImpactGuard(params, self.dt, inertia, **opts)
            except TypeError as exc:
                raise ConfigError(f"OS.impact_options: {exc}") from None

    def reset(self, seed: int | None = None) -> None:
        """Clear the per-episode counters (the action itself keeps no state)."""
        self.last_result = None
        self._counts = dict.fromkeys(self._counts, 0)
        if self.guard is not None:
            self.guard.reset()

    def act(self, obs: Observation) -> np.ndarray:
        """Solve the QP for this observation and return ``k`` [N/m], shape (3,)."""
        t = obs["tank_energy"]
        tank = (
            t.item() if type(t) is np.ndarray and t.size == 1 else float(np.asarray(t, dtype=np.float64).reshape(-1)[0])
        )
        k_prev = obs["stiffness_prev"]
        applied = self.damping is DampingModel.APPLIED
        damping_force = np.asarray(obs["damping_force_prev"], dtype=np.float64) if applied else None
        res = self.solver.solve(
            obs["pos_error"], obs["vel"], obs["ref_force"], k_prev, tank, self.dt, damping_force=damping_force
        )
        self.last_result = res
        c = self._counts
        c["decisions"] += 1
        if res.tank_active:
            c["tank_active"] += 1
        status = res.status
        if status is not _OPTIMAL:
            c["tank_depleted"] += status == SolveStatus.TANK_DEPLETED
            c["infeasible"] += status == SolveStatus.INFEASIBLE_RELAXED
        k = np.array(res.k, dtype=np.float64)
        if self.guard is not None:
            if damping_force is None:
                d_prev = 2.0 * self.params.damping_ratio * np.sqrt(np.asarray(k_prev, dtype=np.float64))
                damping_force = d_prev * np.asarray(obs["vel"], dtype=np.float64)
            k = self.guard.adjust(obs, k, damping_force)
        return k

    def episode_stats(self) -> dict[str, Any]:
        """Decisions, and how many had the tank row active, the tank depleted, or an infeasible (relaxed) QP.

        With ``impact_aware``, also how many decisions found the pad off the table, capped ``k_z`` for the
        predicted inertial force, or scaled ``k`` back onto the tank row.
        """
        out = dict(self._counts)
        if self.guard is not None:
            out.update(self.guard.counts)
        return out
