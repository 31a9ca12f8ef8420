"""The passivity shield: any stiffness policy, made passive by projecting its proposal onto the tank's set.

Each decision the shield reads the observation the wrapped policy saw and
builds the tank row of eq. (17) for the stiffness ``k`` held over the next
decision (``n = decision_every`` ticks of ``dt``, ``h = n dt``), with the
environment's own tank arithmetic (:mod:`vicbench.optimize.tank`): a single
half-space in ``k``::

    T_pred(k) = base + sum_j c_j (k_j - k_min_j)  >=  eps + reserve

with ``T = obs["tank_energy"]``, ``e = obs["pos_error"]``, ``xd = obs["vel"]``,
``xd^T D xd`` the dissipation the env's tank stores for that decision (``D =
diag(2 zeta sqrt(obs["stiffness_prev"]))`` with ``tank_damping="eq16"``; with
``"applied"`` the controller's full damping matrix, ``obs["damping_force_prev"]
. xd``) and ``sigma = 0`` at the ceiling:

* ``n = 1``: ``base = T + dt sigma xd^T D xd``, ``c_j = dt e_j xd_j``: the env's
  next tank value exactly (same inputs, same arithmetic), so ``T >= eps``
  holds at every tick.
* ``n > 1``: ``k`` is held while ``e`` and ``xd`` evolve, and a stiffer spring
  releases its displacement faster, which drains more than the first tick's
  ``e xd`` predicts (measured: under the tank-draining adversary the plain
  row of eq. (17) with ``h`` lets ``T`` fall to 0.386 J on the disturbed task).
  The row takes the second-order expansion of ``integral_0^h e_j xd_j dt``
  with the worst case of the extra acceleration ``-(k_j - k_prev_j) e_j / m``
  (``k_j - k_prev_j <= k_max_j - k_min_j``, ``m`` a lower bound on the
  end-effector's Cartesian mass: default 1 kg, against the MOCA's 3-8 kg, so
  that it also covers the friction and contact accelerations the expansion
  leaves out; with 2 kg random proposals still fell 0.8 mJ short of the
  prediction on one decision in 4000, with 1 kg none did)::

      c_j = h e_j xd_j + h^2 / 2 ((xd_j - xd_d,j) xd_j - (k_max_j - k_min_j) e_j^2 / m)

  and credits the dissipation of the first tick only (``base = T + dt sigma
  xd^T D xd``: the velocity may drop within the decision). Both keep it a
  half-space, and ``reserve`` (default :data:`DEFAULT_RESERVE` for
  ``n > 1``) absorbs the rest.

The row and the box ``k_min <= k <= k_max`` form one half-space intersected
with a box, so the Euclidean projection of a proposal ``p`` is
``k(lam) = clip(p + lam c, k_min, k_max)`` with the multiplier ``lam >= 0`` the
root of the nondecreasing, piecewise-linear ``T_pred(k(lam))``:
:func:`project_onto_tank_set` walks its (at most three) breakpoints and solves
the last linear piece exactly.

* A proposal inside the box that satisfies the row is returned unchanged, bit
  for bit (the very values the policy returned).
* A violating proposal is projected onto the row moved
  :data:`PROJECTION_MARGIN` inside, so rounding cannot put it back outside.
* No stiffness satisfies the row (the port is closed, ``T <= eps``, or the
  row cannot be met): ``k = k_min``, whose port power is exactly zero, so the
  tank cannot lose energy whatever the robot does (the QP's "depleted" answer).

The row is built from the observation before the wrapped policy sees it, so
a policy writing into its observation cannot change what the shield enforces;
a proposal that is not three finite numbers within the action bounds is the
policy's error (:class:`~vicbench.errors.PolicyError`), shielded or not.

``tests/test_shield.py`` checks ``T >= eps`` at every tick under random
proposals and under the tank-draining adversary (``k = k_max`` where
``e_j xd_j < 0``, else ``k_min``) on the nominal and disturbed tasks, with one
tick and 20 ticks per decision.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vicbench.errors import ConfigError, PolicyError
from vicbench.policies.checked import BOUND_TOLERANCE
from vicbench.policies.env_access import action_bounds, control_dt, qp_params
from vicbench.policies.protocol import Observation, StiffnessPolicy

__all__ = [
    "DEFAULT_MASS",
    "DEFAULT_RESERVE",
    "PROJECTION_MARGIN",
    "SHIELD_SUFFIX",
    "ShieldedPolicy",
    "TankRow",
    "project_onto_tank_set",
    "shielded",
    "tank_row",
]

SHIELD_SUFFIX: str = "+shield"
"""A policy name ending in this (``"RL+shield"``, ``"pkg.mod:Cls+shield"``) is built shielded."""

PROJECTION_MARGIN: float = 1e-9
"""J: a projected proposal lands this far inside the row, so rounding cannot cross it."""

DEFAULT_RESERVE: float = 2e-3
"""J kept above ``eps`` by the row when a decision spans more than one tick (0 for one tick)."""

DEFAULT_MASS: float = 1.0
"""kg: lower bound on the end-effector's Cartesian mass used by the multi-tick row."""


class TankRow:
    """The tank row of one decision: ``T_pred(k) >= floor``, affine in ``k`` (see the module docstring).

    Attributes:
        c: ``dT_pred / dk_j`` [J/(N/m)], a tuple of three floats.
        floor: ``eps + reserve`` [J].
        open: the tank's port is open (``T > eps``); when closed no stiffness satisfies the row.
        k_min: the stiffness floor of the tank's port [N/m].
    """

    __slots__ = ("_base", "_exact", "c", "floor", "k_min", "open")

    def __init__(
        self,
        c: tuple[float, float, float],
        base: float,
        floor: float,
        k_min: tuple[float, float, float],
        open: bool,
        exact: tuple[float, float, float, tuple[float, ...], tuple[float, ...]] | None = None,
    ) -> None:
        self.c, self.floor, self.k_min, self.open = c, floor, k_min, open
        self._base = base
        self._exact = exact

    def predicted(self, k: Any) -> float:
        """``T_pred(k)`` [J]; with one tick per decision in the env tank's exact order of operations."""
        k0, k1, k2 = (float(v) for v in k)
        m0, m1, m2 = self.k_min
        if self._exact is not None:
            t, h, diss, (e0, e1, e2), (v0, v1, v2) = self._exact
            if not self.open:  # the env's port is closed: no port power
                return t + h * diss
            return t + h * (diss + ((k0 - m0) * e0 * v0 + (k1 - m1) * e1 * v1 + (k2 - m2) * e2 * v2))
        c0, c1, c2 = self.c
        return self._base + (c0 * (k0 - m0) + c1 * (k1 - m1) + c2 * (k2 - m2))

    def satisfied(self, k: Any) -> bool:
        """The port is open and ``T_pred(k) >= floor``."""
        return self.open and self.predicted(k) >= self.floor


def tank_row(obs: Observation, env: Any, reserve: float = 0.0, mass: float = DEFAULT_MASS) -> TankRow:
    """The tank row for the decision that starts at ``obs`` in ``env`` (module docstring).

    ``reserve`` (J) raises the floor above ``eps``; ``mass`` (kg) is the Cartesian
    mass bound of the multi-tick row (unused with one tick per decision).
    """
    qp = qp_params(env)
    h = control_dt(env)
    p = getattr(env.unwrapped, "params", None)
    mode = getattr(p, "tank_damping", "eq16")
    dt = float(getattr(p, "dt", h))
    t = float(np.asarray(obs["tank_energy"], dtype=np.float64).reshape(-1)[0])
    e = np.asarray(obs["pos_error"], dtype=np.float64).reshape(3)
    v = np.asarray(obs["vel"], dtype=np.float64).reshape(3)
    e0, e1, e2 = e.tolist()
    v0, v1, v2 = v.tolist()
    t_max = math.inf if qp.T_max is None else qp.T_max
    sigma = 0.0 if t >= t_max else 1.0
    if str(getattr(mode, "value", mode)) == "applied" and "damping_force_prev" in obs:
        # the full damping matrix the controller applied: xd^T D_prev xd = (D_prev xd) . xd
        f0, f1, f2 = np.asarray(obs["damping_force_prev"], dtype=np.float64).reshape(3).tolist()
        diss = sigma * (f0 * v0 + f1 * v1 + f2 * v2)
    else:
        if str(getattr(mode, "value", mode)) == "applied":
            d0, d1, d2 = np.asarray(obs["damping_prev"], dtype=np.float64).reshape(3).tolist()
        else:  # eq. (16) from the previous stiffness, as the env's tank
            z2 = 2.0 * qp.damping_ratio
            p0, p1, p2 = np.asarray(obs["stiffness_prev"], dtype=np.float64).reshape(3).tolist()
            d0, d1, d2 = z2 * math.sqrt(p0), z2 * math.sqrt(p1), z2 * math.sqrt(p2)
        diss = sigma * (d0 * v0 * v0 + d1 * v1 * v1 + d2 * v2 * v2)
    floor = qp.eps + float(reserve)
    if h <= dt * (1.0 + 1e-9):  # one tick: the env's next tank value exactly
        c = (h * e0 * v0, h * e1 * v1, h * e2 * v2)
        exact = (t, h, diss, (e0, e1, e2), (v0, v1, v2))
        return TankRow(c, t + h * diss, floor, qp.k_min, t > qp.eps, exact=exact)
    edot = v - np.asarray(obs["ref_vel"], dtype=np.float64).reshape(3)
    span = np.asarray(qp.k_max) - np.asarray(qp.k_min)
    cc = h * e * v + 0.5 * h * h * (edot * v - span * e * e / mass)
    c0, c1, c2 = cc.tolist()
    return TankRow((c0, c1, c2), t + dt * diss, floor, qp.k_min, t > qp.eps)


def project_onto_tank_set(proposal: Any, row: TankRow, k_max: Any) -> np.ndarray:
    """Euclidean projection of ``proposal`` onto ``{k_min <= k <= k_max, T_pred(k) >= floor}``.

    Returns ``proposal`` itself (same values, bit for bit) when it already lies
    in the set, ``k_min`` when the set is empty (port closed, or the row cannot
    be met), otherwise the exact projection onto the row moved
    :data:`PROJECTION_MARGIN` inside.
    """
    k_prop = np.asarray(proposal, dtype=np.float64)
    if k_prop.shape != (3,):
        k_prop = k_prop.reshape(3)
    lo = np.asarray(row.k_min, dtype=np.float64)
    hi = np.asarray(k_max, dtype=np.float64).reshape(3)
    inside_box = bool(np.all(k_prop >= lo) and np.all(k_prop <= hi))
    if inside_box and row.satisfied(k_prop):
        return k_prop
    if not row.open:
        return lo.copy()
    p = np.minimum(np.maximum(k_prop, lo), hi)
    if row.satisfied(p):
        return p
    b = np.array(row.c)
    target = row.floor + PROJECTION_MARGIN
    best = np.where(b > 0.0, hi, lo)  # the row's maximum over the box
    if not row.predicted(best) >= target:
        return lo.copy()
    # k(lam) = clip(p + lam b): axis j moves while lam < its breakpoint (it reaches hi_j or lo_j).
    with np.errstate(divide="ignore", invalid="ignore"):
        stops = np.where(b > 0.0, (hi - p) / b, np.where(b < 0.0, (lo - p) / b, 0.0))
    lam_prev = 0.0
    g = row.predicted(p) - target
    moving = (b != 0.0) & (stops > 0.0)
    for lam_stop in sorted(set(stops[moving].tolist())):
        slope = float(np.sum(b[moving] ** 2))
        if slope > 0.0 and g + slope * (lam_stop - lam_prev) >= 0.0:
            lam = lam_prev - g / slope
            k = np.minimum(np.maximum(p + lam * b, lo), hi)
            return k if row.predicted(k) >= target else _nudge(k, row, hi, target)
        g += slope * (lam_stop - lam_prev)
        lam_prev = lam_stop
        moving &= stops > lam_stop
    return best


def _nudge(k: np.ndarray, row: TankRow, hi: np.ndarray, target: float) -> np.ndarray:
    """The last bits of rounding: move the free axes along ``b`` until the row holds."""
    b = np.array(row.c)
    lo = np.asarray(row.k_min, dtype=np.float64)
    step = 1e-12 * np.maximum(1.0, np.abs(k))
    for _ in range(64):
        if row.predicted(k) >= target:
            return k
        k = np.minimum(np.maximum(k + np.sign(b) * step, lo), hi)
        step = step * 2.0
    return lo.copy()


class ShieldedPolicy:
    """``policy`` with every proposal projected onto the tank's allowed set (see the module docstring).

    Args:
        policy: any stiffness policy (``reset(seed)``, ``act(obs)``).
        env: the environment it runs in (its QP/tank parameters, ``control_dt``, ``tank_damping``).
        reserve: J the row keeps above ``eps``; ``None``: :data:`DEFAULT_RESERVE` when a
            decision spans several ticks, 0 for one tick.
        mass: kg, lower bound on the Cartesian mass for the multi-tick row (> 0).

    :meth:`episode_stats` reports ``shield_decisions``, ``shield_changed``
    (decisions whose proposal was modified), ``shield_changed_fraction``,
    ``shield_mean_change`` and ``shield_max_change`` (Euclidean norm of the
    change, N/m; the mean is over all decisions), plus the wrapped policy's own
    statistics prefixed ``inner_``.
    """

    suffix: str = SHIELD_SUFFIX
    """Appended to the wrapped policy's name (a subclass with another projection has its own)."""

    def __init__(
        self, policy: StiffnessPolicy, env: Any, reserve: float | None = None, mass: float = DEFAULT_MASS
    ) -> None:
        if not (callable(getattr(policy, "act", None)) and callable(getattr(policy, "reset", None))):
            raise ConfigError(f"shielded: expected a policy with reset(seed) and act(obs), got {type(policy).__name__}")
        self.policy = policy
        self.env = env
        qp = qp_params(env)
        ticks = round(control_dt(env) / float(getattr(env.unwrapped.params, "dt", control_dt(env))))
        if reserve is None:
            reserve = DEFAULT_RESERVE if ticks > 1 else 0.0
        if isinstance(reserve, bool) or not isinstance(reserve, (int, float)) or not 0.0 <= reserve < 1e3:
            raise ConfigError(f"shielded: reserve must be a number of joules in [0, 1000), got {reserve!r}")
        if isinstance(mass, bool) or not isinstance(mass, (int, float)) or not 1e-3 <= mass <= 1e4:
            raise ConfigError(f"shielded: mass must be a number of kg in [0.001, 10000], got {mass!r}")
        self.reserve = float(reserve)
        self.mass = float(mass)
        self._k_max = np.array(qp.k_max, dtype=np.float64)
        self._low, self._high = action_bounds(env)
        self._slack = BOUND_TOLERANCE * np.maximum(1.0, np.maximum(np.abs(self._low), np.abs(self._high)))
        self.name = f"{getattr(policy, 'name', type(policy).__name__)}{self.suffix}"
        self._clear()

    def _clear(self) -> None:
        self._decisions = 0
        self._changed = 0
        self._sum_change = 0.0
        self._max_change = 0.0

    def reset(self, seed: int | None = None) -> None:
        """Reset the wrapped policy and the shield's counters."""
        self.policy.reset(seed=seed)
        self._clear()

    def act(self, obs: Observation) -> np.ndarray:
        """The wrapped policy's proposal, projected when it violates the tank row.

        The row is built from ``obs`` *before* the wrapped policy sees it, so a policy
        that writes into its observation (``obs["tank_energy"][:] = 100``, an in-place
        normalisation) cannot change what the shield enforces. A proposal that is not
        three finite numbers within the action bounds is the policy's error
        (:class:`PolicyError`), exactly as without the shield: the shield never hides it.
        """
        row = tank_row(obs, self.env, self.reserve, self.mass)
        raw = self.policy.act(obs)
        try:
            proposal = np.asarray(raw, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise PolicyError(f"shield: the wrapped policy returned {type(raw).__name__}, not numbers") from exc
        if proposal.shape != (3,) or not np.all(np.isfinite(proposal)):
            raise PolicyError(f"shield: the wrapped policy returned {proposal.tolist()!r}, not 3 finite numbers")
        if np.any(proposal < self._low - self._slack) or np.any(proposal > self._high + self._slack):
            raise PolicyError(
                f"shield: the wrapped policy returned {proposal.tolist()} N/m outside the action bounds "
                f"[{self._low.tolist()}, {self._high.tolist()}] (the shield projects passive proposals, "
                "it does not repair broken ones)"
            )
        k = self._project(proposal, row)
        self._decisions += 1
        if k is not proposal:
            change = float(np.linalg.norm(k - proposal))
            if change > 0.0:
                self._changed += 1
                self._sum_change += change
                self._max_change = max(self._max_change, change)
        return k

    def _project(self, proposal: np.ndarray, row: TankRow) -> np.ndarray:
        """The proposal made to satisfy ``row``: :func:`project_onto_tank_set` (``proposal`` itself if it does)."""
        return project_onto_tank_set(proposal, row, self._k_max)

    def episode_stats(self) -> dict[str, Any]:
        """How often and how much the shield changed the proposals this episode (and the inner stats)."""
        n = self._decisions
        stats: dict[str, Any] = {
            "shield_decisions": n,
            "shield_changed": self._changed,
            "shield_changed_fraction": self._changed / n if n else math.nan,
            "shield_mean_change": self._sum_change / n if n else math.nan,
            "shield_max_change": self._max_change,
        }
        inner = getattr(self.policy, "episode_stats", None)
        if callable(inner):
            for key, value in dict(inner() or {}).items():
                stats[f"inner_{key}"] = value
        return stats


def shielded(
    policy: StiffnessPolicy, env: Any, reserve: float | None = None, mass: float = DEFAULT_MASS
) -> ShieldedPolicy:
    """``policy`` made passive: each decision, its proposal projected onto the set the energy tank allows."""
    return ShieldedPolicy(policy, env, reserve=reserve, mass=mass)
