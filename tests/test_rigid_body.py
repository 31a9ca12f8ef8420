"""The compiled rigid-body terms against Pinocchio (their oracle) on the MOCA model and on random chains."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from vicbench.control.model_views import ModelViews, rigid_body_model
from vicbench.errors import ConfigError
from vicbench.kernels.rigid_body import rigid_body_terms
from vicbench.robot.pinocchio_model import build_pinocchio_model


def _pinocchio(model: pin.Model, q: np.ndarray, qd: np.ndarray) -> dict[str, np.ndarray]:
    data = model.createData()
    pin.computeAllTerms(model, data, q, qd)
    pin.computeCoriolisMatrix(model, data, q, qd)
    return {
        "rot": np.array([data.oMi[i].rotation for i in range(1, model.njoints)]),
        "pos": np.array([data.oMi[i].translation for i in range(1, model.njoints)]),
        "jac": data.J.copy(),
        "m": data.M.copy(),
        "nle": data.nle.copy(),
        "g": data.g.copy(),
        "ct_qd": data.C.T @ qd,
    }


def _compiled(model: pin.Model, q: np.ndarray, qd: np.ndarray) -> dict[str, np.ndarray]:
    n = model.nv
    out = {
        "rot": np.empty((n, 3, 3)), "pos": np.empty((n, 3)), "jac": np.empty((6, n)), "m": np.empty((n, n)),
        "nle": np.empty(n), "g": np.empty(n), "ct_qd": np.empty(n),
    }  # fmt: skip
    rigid_body_terms(*rigid_body_model(model), q, qd, *out.values())
    return out


def _assert_agree(model: pin.Model, rng: np.random.Generator, trials: int, q_scale: float = 2.0) -> None:
    for _ in range(trials):
        q = rng.uniform(-q_scale, q_scale, model.nq)
        qd = rng.normal(0.0, 1.5, model.nv)
        got, ref = _compiled(model, q, qd), _pinocchio(model, q, qd)
        for name, value in ref.items():
            scale = max(1.0, float(np.max(np.abs(value))))
            err = float(np.max(np.abs(got[name] - value))) / scale
            assert err < 1e-12, f"{name}: relative error {err:.2e}"
        assert np.array_equal(got["m"], got["m"].T)


def test_the_moca_terms_are_pinocchios():
    """M, C qd + g, g, C^T qd, joint placements and Jacobians at 300 random states (|q| <= 2, qd ~ N(0, 1.5))."""
    _assert_agree(build_pinocchio_model(), np.random.default_rng(0), 300)


def _random_tree(rng: np.random.Generator, n: int) -> pin.Model:
    """A tree of n 1-DoF joints (prismatic/revolute, aligned and unaligned axes) with random inertias, in
    depth-first order (each joint's parent is the last joint added or one of its ancestors: every subtree is a
    contiguous range of joints, as Pinocchio's algorithms require)."""
    model = pin.Model()
    path = [0]  # the last joint added and its ancestors (0: the universe)
    kinds = [pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ, pin.JointModelPX, pin.JointModelPY,
             pin.JointModelPZ]  # fmt: skip
    for i in range(n):
        parent = path[int(rng.integers(0, len(path)))]
        path = path[: path.index(parent) + 1]
        if rng.uniform() < 0.25:
            axis = rng.normal(size=3)
            joint = (pin.JointModelRevoluteUnaligned if rng.uniform() < 0.5 else pin.JointModelPrismaticUnaligned)(
                *(axis / np.linalg.norm(axis))
            )
        else:
            joint = kinds[int(rng.integers(0, len(kinds)))]()
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.3)
        jid = model.addJoint(parent, joint, placement, f"j{i}")
        path.append(jid)
        a = rng.normal(size=(3, 3))
        inertia = pin.Inertia(float(rng.uniform(0.1, 5.0)), rng.normal(size=3) * 0.2, a @ a.T + 0.01 * np.eye(3))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
    return model


@pytest.mark.parametrize("seed", range(6))
def test_random_trees_of_one_dof_joints_are_pinocchios(seed):
    rng = np.random.default_rng(100 + seed)
    _assert_agree(_random_tree(rng, int(rng.integers(1, 12))), rng, 30)


def test_views_evaluate_once_per_state_and_refuse_other_joints():
    model = build_pinocchio_model()
    views = ModelViews(model)
    q, qd = np.full(10, 0.1), np.full(10, 0.2)
    views.evaluate(q, qd)
    m_before = views.mass_matrix.copy()
    views.mass_matrix[:] = 0.0
    views.evaluate(q, qd)  # the same state: not recomputed
    assert not views.mass_matrix.any()
    views.evaluate_new_state(q, qd)
    assert np.array_equal(views.mass_matrix, m_before)
    free = pin.Model()
    free.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "free")
    with pytest.raises(ConfigError, match="1-DoF"):
        rigid_body_model(free)
