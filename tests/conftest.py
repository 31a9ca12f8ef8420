"""Shared fixtures and the hypothesis profile; helpers the tests import live in ``tests/helpers.py``."""

from __future__ import annotations

import os

# Headless offscreen rendering (must be set before mujoco is imported).
os.environ.setdefault("MUJOCO_GL", "egl")
# The suite compiles a cold kernel cache in each process at the first call, as numba does; the background
# compile with interpreted kernels meanwhile (the default for users) has its own tests (test_kernel_tiers.py).
os.environ.setdefault("VICBENCH_COMPILE", "foreground")

import numpy as np
import pytest
from hypothesis import settings

# Property tests draw the same examples on every run and machine (a CI result is reproducible, not luck);
# VICBENCH_HYPOTHESIS_PROFILE=explore draws fresh ones when looking for new counterexamples.
settings.register_profile("vicbench", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("VICBENCH_HYPOTHESIS_PROFILE", "vicbench"))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
