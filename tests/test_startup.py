"""Start-up: lazy imports, the on-disk reference cache, the start pose computed once, the cold-cache message."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import vicbench
from vicbench.envs import reference as ref_mod
from vicbench.kernels import jit

ROOT = Path(__file__).resolve().parent.parent


def test_making_an_env_imports_neither_scikit_learn_nor_the_learning_pipeline() -> None:
    code = (
        "import sys, gymnasium as gym, vicbench\n"
        "env = gym.make(vicbench.ENV_IDS['nominal'], max_episode_seconds=0.01)\n"
        "env.reset(seed=0)\n"
        "print(sorted(m for m in ('sklearn', 'vicbench.learning.gmm', 'vicbench.learning.alignment') "
        "if m in sys.modules))\n"
    )
    env = {"PYTHONPATH": str(ROOT), "PATH": "", "VICBENCH_COMPILE": "foreground"}
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_the_learning_package_still_exports_every_name() -> None:
    import vicbench.learning as learning

    for name in learning.__all__:
        assert getattr(learning, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        learning.nope  # noqa: B018


def test_the_disk_cached_reference_is_the_evaluated_one_bit_for_bit(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(jit, "CACHE_DIR", tmp_path / "kernels")
    path = str(ref_mod.default_reference_path())
    fresh = ref_mod.evaluate_reference(path, 3.0)
    cache = ref_mod._disk_cache_path(path, 3.0)
    assert cache is not None and cache.parent.parent == tmp_path
    ref_mod._load.cache_clear()
    first = ref_mod.load_reference(path, 3.0)  # evaluates and writes the cache
    assert cache.is_file()
    ref_mod._load.cache_clear()
    loaded = ref_mod.load_reference(path, 3.0)  # reads it
    for r in (first, loaded):
        assert r.trajectory.mean.tobytes() == fresh.trajectory.mean.tobytes()
        assert r.force_std.tobytes() == fresh.force_std.tobytes()
        assert r.phase_of_tick.tobytes() == fresh.phase_of_tick.tobytes()
        assert r.windows == fresh.windows
        assert (r.trajectory.t_start, r.trajectory.rate_hz) == (fresh.trajectory.t_start, fresh.trajectory.rate_hz)
        assert not r.trajectory.mean.flags.writeable and not r.force_std.flags.writeable
    assert list(cache.parent.glob("*.tmp")) == []
    ref_mod._load.cache_clear()


def test_a_damaged_reference_cache_is_recomputed(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(jit, "CACHE_DIR", tmp_path / "kernels")
    path = str(ref_mod.default_reference_path())
    cache = ref_mod._disk_cache_path(path, 3.0)
    assert cache is not None
    cache.parent.mkdir(parents=True)
    cache.write_bytes(b"not an npz")
    ref_mod._load.cache_clear()
    r = ref_mod.load_reference(path, 3.0)
    assert r.trajectory.mean.tobytes() == ref_mod.evaluate_reference(path, 3.0).trajectory.mean.tobytes()
    assert np.load(cache)["mean"].shape == r.trajectory.mean.shape  # rewritten
    ref_mod._load.cache_clear()


def test_a_different_threshold_or_model_is_a_different_cache_entry(tmp_path, monkeypatch) -> None:
    import shutil

    monkeypatch.setattr(jit, "CACHE_DIR", tmp_path / "kernels")
    path = str(ref_mod.default_reference_path())
    other = tmp_path / "m.npz"
    shutil.copy(path, other)
    with open(other, "ab") as f:
        f.write(b"\0")  # same model for the loader? no: other bytes, other key
    keys = {ref_mod._disk_cache_path(path, 3.0), ref_mod._disk_cache_path(path, 2.0)}
    keys.add(ref_mod._disk_cache_path(str(other), 3.0))
    assert len(keys) == 3
    monkeypatch.setattr(jit, "CACHE_DIR", None)
    assert ref_mod._disk_cache_path(path, 3.0) is None


def test_the_start_configuration_is_solved_once_and_is_the_ik_solution() -> None:
    from vicbench.envs import table_cleaning
    from vicbench.robot.ik import TOOL_DOWN, solve_arm_ik

    a = gym.make(vicbench.ENV_IDS["nominal"], max_episode_seconds=0.01).unwrapped
    b = gym.make(vicbench.ENV_IDS["disturbed"], max_episode_seconds=0.01).unwrapped
    assert a.start_configuration is b.start_configuration
    assert not a.start_configuration.flags.writeable
    seed = np.concatenate([np.zeros(3), a.loop.plant.params.arm_init])
    solved = solve_arm_ik(a.loop.controller.terms.model, a.reference.trajectory.mean[0, 0:3], TOOL_DOWN, seed)
    assert solved.tobytes() == a.start_configuration.tobytes()
    assert len(table_cleaning._START_CONFIGURATIONS) >= 1


def test_env_access_gives_a_copy_of_the_start_configuration() -> None:
    from vicbench.policies.env_access import start_configuration

    env = gym.make(vicbench.ENV_IDS["nominal"], max_episode_seconds=0.01)
    q = start_configuration(env)
    assert q is not None and q.shape == (7,)
    q[0] += 1.0
    assert env.unwrapped.start_configuration[0] != q[0]
    assert start_configuration(object()) is None


def test_cached_needs_every_named_kernel(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(jit, "CACHE_DIR", tmp_path)
    assert not jit.cached("env_tick.observe")
    (tmp_path / "kernels_abc").mkdir()
    (tmp_path / "kernels_abc" / "env_tick.observe-143.py311.nbi").write_bytes(b"")
    assert jit.cached("env_tick.observe")
    assert not jit.cached("env_tick.observe", "env_tick.control")
    monkeypatch.setattr(jit, "CACHE_DIR", None)
    assert not jit.cached("env_tick.observe")


def test_a_cold_cache_is_announced_once_per_process(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(jit, "CACHE_DIR", tmp_path)
    monkeypatch.setattr(jit, "_announced", False)
    out = io.StringIO()
    assert jit.announce_compile(("env_tick.observe",), out)
    assert jit.announce_compile(("env_tick.observe",), out)  # still cold, but said already
    text = out.getvalue()
    assert text.count("\n") == 1
    assert f"compiling kernels, once per install, ~{jit.COMPILE_SECONDS} s" in text
    assert str(tmp_path) in text


def test_gym_make_says_so_on_stderr_when_the_kernels_are_not_cached(monkeypatch, capsys) -> None:
    monkeypatch.setenv("VICBENCH_COMPILE", "foreground")  # the background policy: tests/test_kernel_tiers.py
    monkeypatch.setattr(jit, "_announced", False)
    monkeypatch.setattr(jit, "cached", lambda *names: False)
    gym.make(vicbench.ENV_IDS["nominal"], max_episode_seconds=0.01)
    assert "compiling kernels, once per install" in capsys.readouterr().err
    monkeypatch.setattr(jit, "_announced", False)
    monkeypatch.setattr(jit, "cached", lambda *names: True)
    gym.make(vicbench.ENV_IDS["nominal"], max_episode_seconds=0.01)
    assert "compiling" not in capsys.readouterr().err


def test_the_models_are_built_once_per_process_and_each_env_gets_its_own_copy() -> None:
    from vicbench.robot import mujoco_model, pinocchio_model
    from vicbench.robot.scene_params import SceneParams

    scene = SceneParams()
    first = mujoco_model.build_moca_model(scene)
    hits = mujoco_model._compiled.cache_info().hits
    second = mujoco_model.build_moca_model(scene)
    assert mujoco_model._compiled.cache_info().hits == hits + 1
    assert first is not second
    fresh = mujoco_model.build_moca_spec(scene).compile()
    for name in ("body_mass", "geom_size", "pair_friction", "actuator_gainprm", "jnt_range", "opt"):
        a, b = getattr(second, name), getattr(fresh, name)
        if name == "opt":
            assert (a.timestep, a.cone, a.solver) == (b.timestep, b.cone, b.solver)
        else:
            assert a.tobytes() == b.tobytes()
    first.pair_friction[0, 0] = 7.0  # the plant changes its friction: other envs must not see it
    assert second.pair_friction[0, 0] == fresh.pair_friction[0, 0]
    p, q = pinocchio_model.build_pinocchio_model(), pinocchio_model.build_pinocchio_model()
    assert p is not q and p == q


def test_vicbench_run_compiles_the_kernels_once_up_front_and_says_why(tmp_path, monkeypatch, capsys) -> None:
    from vicbench import cli

    monkeypatch.setattr(jit, "CACHE_DIR", tmp_path)  # its lock and marker here (the kernels load from their cache)
    monkeypatch.setattr(jit, "_announced", False)
    monkeypatch.setattr(jit, "cached", lambda *names: False)
    cli._warm_kernels()
    err = capsys.readouterr().err
    assert "compiling kernels, once per install" in err
    assert "kernels compiled in" in err
    monkeypatch.setattr(jit, "cached", lambda *names: True)
    cli._warm_kernels()
    assert capsys.readouterr().err == ""


def test_the_warm_up_compiles_every_kernel_the_env_announces(tmp_path) -> None:
    """In a fresh process with an empty kernel cache, ``vicbench run``'s warm-up (an undisturbed tick, on the
    compiled loop, and a disturbed one, on the per-tick path) leaves every kernel of ENV_KERNELS cached."""
    code = (
        "from vicbench import cli\n"
        "from vicbench.kernels import jit\n"
        "from vicbench.envs.table_cleaning import ENV_KERNELS\n"
        "cli._warm_kernels()\n"
        "print([n for n in ENV_KERNELS if not jit.cached(n)])\n"
    )
    env = {"PYTHONPATH": str(ROOT), "PATH": "", "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    assert "kernels compiled in" in out.stderr
    assert out.stdout.strip() == "[]", out.stdout


def test_gmr_is_the_function_whatever_was_imported_first() -> None:
    code = (
        "import types\n"
        "import vicbench.learning.reference\n"  # imports the module vicbench.learning.gmr
        "from vicbench.learning import gmr\n"
        "import vicbench.learning as L\n"
        "print(callable(gmr) and not isinstance(gmr, types.ModuleType) and L.gmr is gmr)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": ""}, capture_output=True,
        text=True, check=True,
    )  # fmt: skip
    assert out.stdout.strip() == "True"
