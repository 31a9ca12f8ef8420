"""One QP problem: the step problem is the N = 1 window; the exact solver's unrolled box (kernel, oracle) = axis_box."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles.python_exact_qp import _box

from vicbench.kernels import exact_qp
from vicbench.optimize import StiffnessQPParams, build_horizon_problem, build_step_problem, make_solver
from vicbench.optimize.problem import axis_box

finite = {"allow_nan": False, "allow_infinity": False}
errors = st.one_of(st.just(0.0), st.floats(-0.2, 0.2, **finite), st.floats(-1e-9, 1e-9, **finite))


@settings(max_examples=400, deadline=None)
@given(
    e=errors,
    c=st.floats(-200.0, 200.0, **finite),
    k_min=st.floats(0.0, 800.0, **finite),
    span=st.floats(0.0, 1000.0, **finite),
    f_max=st.floats(1e-3, 100.0, **finite),
)
def test_exact_solvers_unrolled_box_is_the_general_axis_box(e, c, k_min, span, f_max) -> None:
    k_max = k_min + span
    general = axis_box(e, c, k_min, k_max, f_max)
    lo, hi, lo_tag, hi_tag, relaxed = _box(e, c, k_min, k_max, f_max)
    assert (lo, hi, lo_tag, hi_tag, relaxed) == (
        general.lo,
        general.hi,
        general.lo_tag,
        general.hi_tag,
        general.force_infeasible,
    )
    assert k_min <= general.lo <= general.hi <= k_max
    # ... and so is the compiled kernel's copy (tags as the kernel's integer codes)
    codes = {"none": exact_qp.NONE, "k_min": exact_qp.K_MIN, "k_max": exact_qp.K_MAX}
    codes |= {"f_min": exact_qp.F_MIN, "f_max": exact_qp.F_MAX}
    box = np.zeros(4)
    kernel_relaxed = exact_qp._box(e, c, k_min, k_max, f_max, box)
    assert kernel_relaxed == general.force_infeasible
    assert box.tolist() == [general.lo, general.hi, codes[general.lo_tag.value], codes[general.hi_tag.value]]
    if not general.force_infeasible and e != 0.0:  # inside the box the force bound holds
        for k in (general.lo, general.hi):
            assert abs(k * e + c) <= f_max * (1 + 1e-9) + 1e-9


@settings(max_examples=150, deadline=None)
@given(
    e=st.lists(errors, min_size=3, max_size=3),
    xd=st.lists(st.floats(-0.5, 0.5, **finite), min_size=3, max_size=3),
    F_d=st.lists(st.floats(-40.0, 40.0, **finite), min_size=3, max_size=3),
    k_prev=st.lists(st.floats(200.0, 1000.0, **finite), min_size=3, max_size=3),
    T_prev=st.sampled_from([0.3, 0.4, 0.400001, 0.5, 3.0]),
    F_max=st.sampled_from([5.0, 60.0]),
)
def test_the_step_problem_is_the_n1_window_and_the_exact_solver_agrees_with_it(e, xd, F_d, k_prev, T_prev, F_max):
    params = StiffnessQPParams(F_max=F_max)
    step = build_step_problem(params, e, xd, F_d, k_prev, T_prev, 0.001)
    window = build_horizon_problem(params, [e], [xd], [F_d], k_prev, T_prev, 0.001)
    assert step.boxes == window.boxes[0] and step.T_base == window.T_base[0]
    assert (step.depleted, step.tank_infeasible) == (window.depleted, window.tank_infeasible)
    res = make_solver("exact", params).solve(e, xd, F_d, k_prev, T_prev, 0.001)
    assert res.status == step.status_if_solved
    assert res.energy == step.energy(res.k) or abs(res.energy - step.energy(res.k)) <= 1e-12 * max(1.0, T_prev)
    for j, box in enumerate(step.boxes):  # the exact answer lies in the general problem's boxes (or is k_min)
        assert box.lo - 1e-9 <= res.k[j] <= box.hi + 1e-9 or res.k[j] == params.k_min[j]
    np.testing.assert_allclose(res.cost, step.cost(res.k), rtol=1e-9, atol=1e-9)
