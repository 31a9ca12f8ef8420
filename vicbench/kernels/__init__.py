"""Compiled (numba) kernels of the 1 kHz algebra.

Each module is one piece of the control tick, written as loops over small
arrays and compiled once per machine (``@kernel``, :mod:`vicbench.kernels.jit`):

* :mod:`~vicbench.kernels.linalg`: Cholesky solve, Jacobi eigendecomposition, SO(3) log;
* :mod:`~vicbench.kernels.rigid_body`: M, ``C qd + g``, g, ``C^T qd``, joint placements and Jacobians at
  (q, qd) (Pinocchio's ``computeAllTerms``, compiled);
* :mod:`~vicbench.kernels.kinematics`: TCP pose and Jacobian from the joint results;
* :mod:`~vicbench.kernels.damping`: double-diagonalisation damping;
* :mod:`~vicbench.kernels.impedance`: the whole-body impedance tick (eqs. 1-5, corrected eq. 4);
* :mod:`~vicbench.kernels.observer`: the momentum observer;
* :mod:`~vicbench.kernels.tank`: the energy tank update;
* :mod:`~vicbench.kernels.exact_qp`: the exact N = 1 stiffness QP;
* :mod:`~vicbench.kernels.mujoco_api`: MuJoCo's C entry points (``mj_step1``, ``mj_step2``,
  ``mj_objectVelocity``) called from compiled code;
* :mod:`~vicbench.kernels.foam`: the sponge's foam law and contact layer;
* :mod:`~vicbench.kernels.plant`: one physics step (MuJoCo, the foam law, the Stribeck friction);
* :mod:`~vicbench.kernels.env_tick`: the environment's tick around them.

How Python reaches them: :mod:`~vicbench.kernels.tiers` (``kernels("impedance").impedance_tick(...)``), compiled
or, while a cold cache fills in the background, :mod:`~vicbench.kernels.interpreted` (the same code objects run
by CPython, the compiled bits); :mod:`~vicbench.kernels.jit` is the one place that compiles.

Every kernel has a test oracle, declared in :data:`ORACLES`: a NumPy (or
pure-Python) twin named after it (``kernels/impedance.py`` <->
``control/numpy_impedance.py``), or an outside library; the tests hold the two
equal (to 1e-12, bit for bit where the arithmetic is the same). These pairs are
the only places where the same logic is written twice on purpose.
"""

from __future__ import annotations

ORACLES: dict[str, tuple[str, ...]] = {
    "linalg": ("numpy.linalg", "scipy.linalg.lapack"),
    "kinematics": ("pinocchio",),
    "damping": ("vicbench/control/damping.py",),
    "impedance": ("vicbench/control/numpy_impedance.py",),
    "observer": ("vicbench/control/numpy_observer.py",),
    "tank": ("vicbench/optimize/tank.py",),
    "exact_qp": ("tests/oracles/python_exact_qp.py",),
    "env_tick": ("vicbench/control/numpy_impedance.py", "vicbench/control/numpy_observer.py"),
    "mujoco_api": ("mujoco",),
    "foam": ("vicbench/robot/foam.py",),
    "plant": ("vicbench/robot/plant.py",),
    "rigid_body": ("pinocchio",),
    "scratch": ("numpy",),
    "packed": ("numpy",),
}
"""Kernel module -> its oracles: twin files of this repository (named after the kernel) or outside libraries."""
