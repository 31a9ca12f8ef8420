"""Policies: built-ins, OS against a direct QP call, plug-ins by import path, file and entry point."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from fakes.cleaning_env import NOMINAL_ID, FakeCleaningEnv

from vicbench.errors import ConfigError, VicbenchError
from vicbench.optimize import StiffnessQPParams, make_solver
from vicbench.policies import (
    ENTRY_POINT_GROUP,
    CheckedPolicy,
    OptimalStiffness,
    PolicyError,
    StiffnessPolicy,
    StiffnessPolicyBase,
    available_policies,
    make_policy,
)
from vicbench.policies.registry import BUILTIN_POLICIES, policy_label


@pytest.fixture
def env() -> Iterator[gym.Env]:
    e = gym.make(NOMINAL_ID)
    yield e
    e.close()


class ScaledPolicy(StiffnessPolicyBase):
    """A plug-in for the tests: ``k = k_min * scale``."""

    name = "scaled"

    def __init__(self, env: gym.Env, scale: float = 2.0) -> None:
        self.k = np.asarray(env.unwrapped.params.qp.k_min, dtype=float) * scale
        self.seed: int | None = None

    def reset(self, seed: int | None = None) -> None:
        self.seed = seed

    def act(self, obs):
        return self.k.copy()


def _obs(rng: np.random.Generator, tank: float = 0.8) -> dict[str, np.ndarray]:
    return {
        "pos": rng.normal(size=3),
        "vel": rng.normal(0.0, 0.05, 3),
        "pos_error": rng.normal(0.0, 0.02, 3),
        "force_est": rng.normal(size=3),
        "ref_pos": rng.normal(size=3),
        "ref_vel": rng.normal(size=3),
        "ref_force": np.array([0.0, 0.0, 15.0]) + rng.normal(0.0, 3.0, 3),
        "ref_force_std": np.ones(3),
        "stiffness_prev": rng.uniform(200.0, 1000.0, 3),
        "tank_energy": np.array([tank]),
        "time": np.array([1.0]),
        "phase": np.array([0.0]),
    }


def test_ls_and_hs_return_k_min_and_k_max_as_fresh_float64_vectors(env: gym.Env, rng) -> None:
    qp = env.unwrapped.params.qp
    for name, expected in (("LS", qp.k_min), ("HS", qp.k_max)):
        policy = make_policy(name, env)
        assert isinstance(policy, StiffnessPolicy)
        policy.reset(seed=3)
        k = policy.act(_obs(rng))
        assert k.dtype == np.float64 and k.shape == (3,)
        np.testing.assert_array_equal(k, expected)
        k[:] = 0.0
        np.testing.assert_array_equal(policy.act(_obs(rng)), expected)


def test_ls_hs_reject_parameters_and_constant_checks_its_bounds(env: gym.Env) -> None:
    with pytest.raises(ConfigError, match="policy 'LS': bad parameters"):
        make_policy("LS", env, k=300.0)
    np.testing.assert_array_equal(make_policy("constant", env, k=500.0).act({}), [500.0] * 3)
    with pytest.raises(ConfigError, match=r"k: \[100.0, 500.0, 500.0\] N/m is outside the action bounds"):
        make_policy("constant", env, k=[100.0, 500.0, 500.0])


@pytest.mark.parametrize("solver", ["exact", "qpsolvers"])
def test_os_equals_a_direct_call_of_the_qp_on_the_same_inputs(env: gym.Env, rng, solver: str) -> None:
    qp = env.unwrapped.params.qp
    dt = env.unwrapped.control_dt
    policy = make_policy("OS", env, solver=solver)
    reference = make_solver(solver, qp)
    for tank in (0.8, 0.41, 0.3):  # open tank, near the floor, depleted
        for _ in range(10):
            obs = _obs(rng, tank)
            k = policy.act(obs)
            res = reference.solve(
                obs["pos_error"], obs["vel"], obs["ref_force"], obs["stiffness_prev"], obs["tank_energy"][0], dt
            )
            np.testing.assert_array_equal(k, np.asarray(res.k))
            assert policy.last_result == res
    assert policy.episode_stats()["decisions"] == 30
    assert policy.episode_stats()["tank_depleted"] == 10


def test_os_is_a_pure_function_of_the_observation(env: gym.Env, rng) -> None:
    policy = make_policy("OS", env)
    obs = _obs(rng)
    first = policy.act(obs)
    for _ in range(3):
        policy.act(_obs(rng))
    policy.reset(seed=9)
    np.testing.assert_array_equal(policy.act(obs), first)


def test_os_parameter_overrides_and_their_validation(env: gym.Env, rng) -> None:
    policy = make_policy("OS", env, Q=100.0)
    assert isinstance(policy, OptimalStiffness)
    assert policy.params == StiffnessQPParams(Q=100.0)
    obs = _obs(rng)
    direct = make_solver("exact", StiffnessQPParams(Q=100.0)).solve(
        obs["pos_error"], obs["vel"], obs["ref_force"], obs["stiffness_prev"], 0.8, env.unwrapped.control_dt
    )
    np.testing.assert_array_equal(policy.act(obs), direct.k)
    with pytest.raises(ConfigError, match=r"OS: unknown parameter\(s\) \['gain'\]"):
        make_policy("OS", env, gain=3.0)
    with pytest.raises(ConfigError, match="unknown stiffness QP solver 'magic'"):
        make_policy("OS", env, solver="magic")


def test_unknown_policy_lists_builtins_and_entry_points(env: gym.Env) -> None:
    with pytest.raises(ConfigError) as err:
        make_policy("XS", env)
    msg = str(err.value)
    assert "unknown policy 'XS'" in msg
    for name in BUILTIN_POLICIES:
        assert repr(name) in msg
    assert f"entry points ({ENTRY_POINT_GROUP})" in msg


def test_plugin_by_import_path_gets_env_and_params(env: gym.Env, rng) -> None:
    policy = make_policy("test_policies:ScaledPolicy", env, scale=3.0)
    np.testing.assert_array_equal(policy.act(_obs(rng)), [600.0] * 3)
    assert policy_label("test_policies:ScaledPolicy") == "ScaledPolicy"
    with pytest.raises(ConfigError, match="cannot import module 'no_such_module_xyz'"):
        make_policy("no_such_module_xyz:Policy", env)
    with pytest.raises(ConfigError, match="has no attribute 'Missing'"):
        make_policy("test_policies:Missing", env)


def test_plugin_by_file_path(env: gym.Env, tmp_path: Path, rng) -> None:
    path = tmp_path / "my_policy.py"
    path.write_text(
        textwrap.dedent(
            """
            import numpy as np

            class Fixed:
                def __init__(self, env, k=333.0):
                    self.k = float(k)

                def reset(self, seed=None):
                    pass

                def act(self, obs):
                    return np.full(3, self.k)
            """
        )
    )
    policy = make_policy(f"{path}:Fixed", env, k=444.0)
    np.testing.assert_array_equal(policy.act(_obs(rng)), [444.0] * 3)


def _install_entry_point(root: Path, name: str, target: str) -> None:
    dist = root / "vicbench_test_plugin-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: vicbench-test-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\n{name} = {target}\n")


def test_plugin_via_entry_point_of_an_installed_distribution(
    env: gym.Env, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, rng
) -> None:
    (tmp_path / "vb_plugin_mod.py").write_text(
        "import numpy as np\n"
        "class Half:\n"
        "    def __init__(self, env):\n"
        "        self.k = np.full(3, 600.0)\n"
        "    def reset(self, seed=None):\n"
        "        pass\n"
        "    def act(self, obs):\n"
        "        return self.k.copy()\n"
    )
    _install_entry_point(tmp_path, "Half", "vb_plugin_mod:Half")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "Half" in available_policies()
    np.testing.assert_array_equal(make_policy("Half", env).act(_obs(rng)), [600.0] * 3)
    with pytest.raises(ConfigError, match=r"entry points \(vicbench\.policies\): 'Half'"):
        make_policy("Quarter", env)
    monkeypatch.delitem(sys.modules, "vb_plugin_mod", raising=False)


class _Bad:
    def __init__(self, out=None, exc: Exception | None = None) -> None:
        self.out, self.exc = out, exc

    def reset(self, seed=None) -> None:
        if self.exc is not None and self.out == "reset":
            raise self.exc

    def act(self, obs):
        if self.exc is not None:
            raise self.exc
        return self.out


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (_Bad(exc=RuntimeError("boom")), "act raised RuntimeError: boom"),
        (_Bad(np.zeros(2)), r"act returned shape \(2,\), expected \(3,\)"),
        (_Bad([300.0, float("nan"), 300.0]), "act returned non-finite stiffness"),
        (_Bad("soft"), "act returned str, not numbers"),
        (_Bad(np.full(3, 5000.0)), "outside the action bounds"),
    ],
)
def test_checked_policy_turns_misbehaviour_into_policy_error(bad: _Bad, message: str) -> None:
    checked = CheckedPolicy(bad, np.full(3, 200.0), np.full(3, 1000.0), "bad")
    with pytest.raises(PolicyError, match=message):
        checked.act({})


def test_checked_policy_clips_rounding_slack_and_wraps_reset_errors() -> None:
    checked = CheckedPolicy(
        _Bad(np.array([1000.0 + 1e-10, 199.9999999999, 500.0])), np.full(3, 200.0), np.full(3, 1000.0), "p"
    )
    np.testing.assert_array_equal(checked.act({}), [1000.0, 200.0, 500.0])
    with pytest.raises(PolicyError, match="reset raised ValueError"):
        CheckedPolicy(_Bad("reset", ValueError("x")), np.zeros(3), np.ones(3), "p").reset(seed=0)


def test_plugin_construction_errors_are_policy_errors(env: gym.Env) -> None:
    with pytest.raises(PolicyError, match="construction failed"):
        make_policy("test_policies:ScaledPolicy", env, unknown=1)
    with pytest.raises(PolicyError, match="without callable reset"):
        make_policy("test_policies:_not_a_policy", env)


def _not_a_policy(env: gym.Env) -> object:
    return object()


def test_sb3_loads_only_the_named_file_and_warns_that_models_are_pickles(tmp_path: Path) -> None:
    env = FakeCleaningEnv()
    (tmp_path / "agent.zip").write_bytes(b"PK not really a model")
    with pytest.raises(
        ConfigError,
        match=r"no stable-baselines3 model at .*agent': not an existing file .*runs code stored in the file",
    ):
        make_policy("SB3", env, path=str(tmp_path / "agent"))  # agent.zip exists, but was not named
    with pytest.raises(ConfigError, match=r"params\.path must name the model file.*load only model files you trust"):
        make_policy("SB3", env)
    with pytest.raises(
        VicbenchError, match=r"agent\.zip. cannot be loaded as a stable-baselines3 .*runs code stored in the file"
    ):
        make_policy("SB3", env, path=str(tmp_path / "agent.zip"))
    doc = (Path(__file__).parents[1] / "docs/policies.md").read_text(encoding="utf-8")
    assert "zip of pickles" in doc and "runs code stored in it" in doc


def test_builtins_are_entry_point_strings_resolved_on_use_like_gymnasium_entry_points() -> None:
    from vicbench.policies.optimal import OptimalStiffness
    from vicbench.policies.registry import resolve_policy

    assert all(isinstance(p, str) and ":" in p for p in BUILTIN_POLICIES.values())
    assert resolve_policy("OS") is OptimalStiffness
    # the registry imports none of the RL policies: the policies layer sits below vicbench.rl
    code = "import sys, vicbench.policies; print(sorted(m for m in sys.modules if m.startswith('vicbench.rl')))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.strip() == "[]"
    from vicbench.rl.policy import TrainedPolicy, load_sb3_policy

    assert resolve_policy("RL") is TrainedPolicy and resolve_policy("SB3") is load_sb3_policy
