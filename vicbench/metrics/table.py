"""The declared list of episode metrics: name, unit, value kind and definition.

:data:`METRICS` is the single source of truth for what
:func:`~vicbench.metrics.compute.compute_metrics` returns (same names, same
order), for the columns of the results tables and for the metric
table (:func:`metrics_markdown`). Notation used in the definitions:

* ``i`` runs over the N control ticks of the record, ``Δt_i = t_{i+1} - t_i``
  (the last tick gets the median spacing ``Δt``);
* ``C`` = contact-phase ticks (``phase`` even: cleaning strokes), ``F`` =
  free-phase ticks (``phase`` odd: returns);
* ``F_i`` = true contact force ``force_true`` (the force the environment
  exerts on the end-effector, +z when pressing on the table), ``F^d_i`` =
  ``ref_force``, ``x_i`` = ``pos``, ``x^d_i`` = ``ref_pos``, ``v_i`` = ``vel``,
  ``k_i`` = ``stiffness``, ``T_i`` = ``tank_energy``.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

__all__ = ["METRICS", "MetricKind", "MetricSpec", "MetricValue", "metric_names", "metrics_markdown"]

MetricKind = Literal["float", "int", "bool", "str"]
"""Python type of a metric value."""

MetricValue = float | int | bool | str
"""What one metric evaluates to."""


class MetricSpec(NamedTuple):
    """One metric: ``name`` (column name), ``unit`` (SI, ``"1"`` if none), ``kind`` and ``definition``."""

    name: str
    unit: str
    kind: MetricKind
    definition: str


METRICS: tuple[MetricSpec, ...] = (
    MetricSpec("steps", "1", "int", "Number of control ticks N recorded."),
    MetricSpec("duration", "s", "float", "Planned length of the episode (``record.duration``)."),
    MetricSpec("recorded_time", "s", "float", "``t_{N-1} - t_0 + Δt``: time actually simulated."),
    MetricSpec(
        "completed_fraction",
        "1",
        "float",
        "``min(1, recorded_time / duration)``, exactly 1.0 when within half a tick of ``duration``; "
        "NaN if ``duration <= 0``.",
    ),
    MetricSpec("safety_stop", "1", "bool", "The episode ended on a safety stop (``record.safety_stop``)."),
    MetricSpec("stop_time", "s", "float", "Time of the safety stop; NaN if none."),
    MetricSpec("stop_reason", "-", "str", "Why the episode stopped early; empty if it did not."),
    MetricSpec(
        "force_rmse_z",
        "N",
        "float",
        "``sqrt(mean_{i in C} (F_{z,i} - F^d_{z,i})^2)``: force tracking along z during the strokes; "
        "NaN if C is empty.",
    ),
    MetricSpec("force_mae_z", "N", "float", "``mean_{i in C} |F_{z,i} - F^d_{z,i}|``; NaN if C is empty."),
    MetricSpec(
        "force_bias_z",
        "N",
        "float",
        "``mean_{i in C} (F_{z,i} - F^d_{z,i})``: < 0 under-presses (LS), > 0 over-presses (HS); NaN if C is empty.",
    ),
    MetricSpec("pos_rmse", "m", "float", "``sqrt(mean_i ||x_i - x^d_i||^2)`` over all ticks (Euclidean norm)."),
    MetricSpec("pos_rmse_contact", "m", "float", "As ``pos_rmse`` over C only; NaN if C is empty."),
    MetricSpec("pos_rmse_free", "m", "float", "As ``pos_rmse`` over F only; NaN if F is empty."),
    MetricSpec(
        "tangential_rmse_contact",
        "m",
        "float",
        "``sqrt(mean_i ||(x_i - x^d_i)_{xy}||^2)`` over the ticks of C in contact: the in-plane tracking error "
        "while wiping, without the intended z offset of x^d below the surface that dominates ``pos_rmse_contact``; "
        "NaN if none.",
    ),
    MetricSpec("peak_force", "N", "float", "``max_i max_j |F_{j,i}|``: largest absolute force on any axis."),
    MetricSpec("peak_force_z", "N", "float", "``max_i |F_{z,i}|``."),
    MetricSpec(
        "force_limit_steps",
        "1",
        "int",
        "Ticks with ``|F_{j,i}| > F^max_j`` on some axis j (``record.force_max``).",
    ),
    MetricSpec(
        "time_above_fmax",
        "s",
        "float",
        "``sum Δt_i`` over the ticks of ``force_limit_steps``: how long the true force exceeded F_max.",
    ),
    MetricSpec(
        "contact_losses",
        "1",
        "int",
        "Times the pad left the table during a stroke for at least ``CONTACT_LOSS_MIN_S`` = 5 ms, counted between "
        "the stroke's first and last wiping tick (in contact with ``F_z >= wipe_force``), so touch-down and the "
        "light flicker of a lift-off are not losses.",
    ),
    MetricSpec(
        "strokes_tracked",
        "1",
        "int",
        "Strokes (phases 0, 2, ...) whose RMSE of ``F_z - F^d_z`` is at most ``SUCCESS_FORCE_BAND`` = 5 N.",
    ),
    MetricSpec(
        "success",
        "1",
        "bool",
        "The episode ran to its end (``completed_fraction`` = 1) without a safety stop and at least "
        "``SUCCESS_STROKE_SHARE`` = 80 % of the task's strokes were tracked (``strokes_tracked``).",
    ),
    MetricSpec(
        "wiped_fraction",
        "1",
        "float",
        "Area of the cleaning path actually wiped over its total area. Path = union over strokes of each segment "
        "swept by the axis-aligned pad footprint ``pad_size`` (centred on the end-effector); wiped = union of the "
        "footprints at ticks with ``in_contact`` and ``F_z >= wipe_force``. Both rasterised on the same 5 mm grid "
        "(a cell belongs to a footprint when its centre does); NaN if there are no strokes.",
    ),
    MetricSpec(
        "stick_slip_x",
        "N",
        "float",
        "Stick-slip intensity along x: RMS of the high-pass-filtered ``F_x`` (``F_x`` minus its centred 0.2 s "
        "moving mean) over sliding ticks S (C, in contact, reference speed ``|v^d_x| >= 0.01`` m/s); only ticks whose "
        "whole window lies in one run of S count. NaN if none.",
    ),
    MetricSpec(
        "stick_events_x",
        "1",
        "int",
        "Stick events along x over S: the speed ratio ``r = v_x sign(v^d_x) / |v^d_x|`` falls below 0.2 (stick) "
        "and later rises above 0.5 (slip) within the same run of S; each completed stick-then-slip counts once.",
    ),
    MetricSpec("tank_min", "J", "float", "``min_i T_i``."),
    MetricSpec("tank_final", "J", "float", "``T_{N-1}``."),
    MetricSpec("tank_below_eps_steps", "1", "int", "Ticks with ``T_i < eps`` (``record.tank_eps``): passivity lost."),
    MetricSpec("mean_k_x", "N/m", "float", "``mean_i k_{x,i}``: time average of the applied stiffness along x."),
    MetricSpec("mean_k_y", "N/m", "float", "``mean_i k_{y,i}``."),
    MetricSpec("mean_k_z", "N/m", "float", "``mean_i k_{z,i}``."),
    MetricSpec(
        "energy_exchanged",
        "J",
        "float",
        "``sum_i F_i . v_i Δt_i``: work done by the environment on the end-effector (> 0: energy into the robot).",
    ),
    MetricSpec("torque_saturation_steps", "1", "int", "Ticks on which some joint torque was saturated."),
    MetricSpec(
        "pad_limit_ticks",
        "1",
        "int",
        "Ticks on which a travel or tilt limit of the pad's contact layer carried force or a corner of the pad's "
        "undeformed face lay below the table by the densification cap (``record.pad_limit``: the foam bottomed "
        "out there, where the foam law alone does not describe the pad).",
    ),
    MetricSpec(
        "foam_law_gap",
        "N",
        "float",
        "``max |F_{z,i} - foam_force_i|`` over the ticks in contact without ``pad_limit``: how far the table's "
        "normal force strayed from the foam law; NaN if there are none.",
    ),
)
"""Every metric of :func:`~vicbench.metrics.compute.compute_metrics`, in output order."""


def metric_names() -> tuple[str, ...]:
    """The metric names in output order."""
    return tuple(m.name for m in METRICS)


def metrics_markdown() -> str:
    """The metric table as GitHub markdown (for docs/environments.md): name, unit, definition."""
    lines = ["| metric | unit | definition |", "|---|---|---|"]
    for m in METRICS:
        definition = m.definition.replace("|", "\\|")
        lines.append(f"| `{m.name}` | {m.unit} | {definition} |")
    return "\n".join(lines) + "\n"
