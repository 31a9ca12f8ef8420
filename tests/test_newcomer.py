"""What a new user meets first (issue 19): plug-ins next to them, rendering, registration, named sweeps, the CLI."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from fakes.cleaning_env import FakeCleaningEnv

import vicbench
from vicbench.benchmark.progress import EpisodeProgress
from vicbench.benchmark.suite import builtin_sweeps, changed_from_builtin, load_suite
from vicbench.benchmark.sweep.config import load_sweep
from vicbench.benchmark.sweep.report import _value_text
from vicbench.envs import rendering
from vicbench.envs.registration import default_episode_steps
from vicbench.errors import ConfigError
from vicbench.policies import make_policy

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = """
import numpy as np


class Half:
    def __init__(self, env):
        space = env.unwrapped.action_space
        self.k = (space.low + space.high) / 2

    def reset(self, seed=None):
        pass

    def act(self, obs):
        return self.k
"""


# -- plug-ins resolve from the working directory, as `python -m` would ---------------------------------


def test_a_module_plug_in_resolves_from_the_working_directory(tmp_path, monkeypatch) -> None:
    (tmp_path / "mypkg_i19").mkdir()
    (tmp_path / "mypkg_i19" / "mod.py").write_text(PLUGIN)
    monkeypatch.chdir(tmp_path)
    here = {str(tmp_path), ""}
    monkeypatch.setattr(
        sys, "path", [p for p in sys.path if p not in here and os.path.realpath(p or ".") != str(tmp_path)]
    )
    policy = make_policy("mypkg_i19.mod:Half", FakeCleaningEnv())
    np.testing.assert_array_equal(policy.act({}), [600.0, 600.0, 600.0])
    assert sys.path[0] == str(tmp_path), "the working directory goes first, as python -m puts it"
    before = list(sys.path)
    make_policy("mypkg_i19.mod:Half", FakeCleaningEnv())
    assert sys.path == before, "added once"


def test_a_file_plug_in_and_a_missing_module_say_what_they_found(tmp_path, monkeypatch) -> None:
    (tmp_path / "half.py").write_text(PLUGIN)
    monkeypatch.chdir(tmp_path)
    policy = make_policy("half.py:Half", FakeCleaningEnv())
    np.testing.assert_array_equal(policy.act({}), [600.0, 600.0, 600.0])
    with pytest.raises(ConfigError, match=r"cannot import module 'nosuchpkg_i19\.mod'"):
        make_policy("nosuchpkg_i19.mod:Half", FakeCleaningEnv())


# -- rendering ------------------------------------------------------------------------------------------


def test_render_fps_is_one_frame_per_step_of_simulated_time() -> None:
    assert rendering.render_fps(0.001) == 1000
    assert rendering.render_fps(0.02) == 50
    assert rendering.render_fps(0.04) == 25
    assert rendering.render_fps(None) == 1000
    env = gym.make(vicbench.ENV_IDS["nominal"], decision_every=20, max_episode_seconds=0.05)
    assert env.metadata["render_fps"] == 50 == round(1.0 / env.unwrapped.control_dt)
    env.close()


def test_no_working_backend_is_a_clear_error(monkeypatch) -> None:
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(rendering, "human_render_available", lambda: False)
    monkeypatch.setattr(rendering, "_probe", lambda backend: f"{backend} library missing")
    rendering.headless_backend.cache_clear()
    try:
        with pytest.raises(
            ConfigError,
            match=r"no display and no off-screen OpenGL backend.*egl: egl library missing; "
            r"osmesa: osmesa library missing.*libegl1.*libosmesa6",
        ):
            rendering.make_renderer(None, 8, 8)
    finally:
        rendering.headless_backend.cache_clear()


def test_a_failing_requested_backend_names_the_variable(monkeypatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    monkeypatch.setattr(rendering, "_context_class", lambda backend: (_ for _ in ()).throw(ImportError("no libOSMesa")))
    with pytest.raises(ConfigError, match=r"MUJOCO_GL='osmesa' \(ImportError: no libOSMesa\); unset MUJOCO_GL"):
        rendering.make_renderer(None, 8, 8)


_HEADLESS_RENDER = """
import gymnasium as gym, numpy as np, vicbench
env = gym.make("vicbench/TableCleaning-v0", render_mode="rgb_array", render_size=(60, 80), max_episode_seconds=0.01)
env.reset(seed=0)
frame = env.render()
assert frame.shape == (60, 80, 3) and frame.dtype == np.uint8, (frame.shape, frame.dtype)
assert frame.std() > 5, "a picture, not a blank frame"
from vicbench.envs.rendering import headless_backend
print("backend", headless_backend()[0])
"""


def test_headless_rgb_array_works_without_mujoco_gl() -> None:
    """No ``MUJOCO_GL``, no display: a frame comes back (this machine kind has EGL), or the error says why."""
    env = {
        k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")
    }
    env["PYTHONPATH"] = str(ROOT)
    proc = subprocess.run(
        [sys.executable, "-c", _HEADLESS_RENDER], env=env, capture_output=True, text=True, timeout=900
    )
    assert proc.returncode == 0, proc.stderr
    assert "backend egl" in proc.stdout or "backend osmesa" in proc.stdout
    assert "GLFWError" not in proc.stderr and "FatalError" not in proc.stderr


def test_record_video_plays_in_real_time(tmp_path) -> None:
    moviepy = pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = gym.make(
        vicbench.ENV_IDS["nominal"],
        render_mode="rgb_array",
        render_size=(48, 64),
        decision_every=50,
        max_episode_seconds=0.5,
    )
    env = RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    steps = 0
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.low)
        steps += 1
        done = terminated or truncated
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    clip = moviepy.VideoFileClip(str(video))
    try:
        assert clip.fps == 20  # 1 / (1 ms x 50)
        assert clip.duration == pytest.approx((steps + 1) / 20, abs=0.06), "one frame per step, reset included"
    finally:
        clip.close()


# -- registration ---------------------------------------------------------------------------------------


def test_registration_enables_the_checker_and_declares_the_episode_length() -> None:
    for env_id in vicbench.ENV_IDS.values():
        spec = gym.registry[env_id]
        assert spec.disable_env_checker is False
        assert spec.max_episode_steps == default_episode_steps() > 60_000
    env = gym.make(vicbench.ENV_IDS["disturbed"], max_episode_seconds=0.05)
    wrappers = []
    e = env
    while hasattr(e, "env"):
        wrappers.append(type(e).__name__)
        e = e.env
    assert "PassiveEnvChecker" in wrappers and "TimeLimit" in wrappers
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env.reset(seed=0)
        for _ in range(5):
            env.step(env.action_space.sample())
    messages = [str(w.message) for w in caught]
    assert not [m for m in messages if "not within the observation space" in m or "precision" in m], messages
    env.close()


def test_the_length_formula_is_the_envs(tmp_path) -> None:
    """``default_episode_steps`` follows the model's time range as the env does (a shorter model: fewer steps)."""
    from vicbench.envs.reference import default_reference_path
    from vicbench.learning import load_model, save_model

    model = load_model(default_reference_path())
    t_max = model.metadata["time_range_s"][1]
    expected = math.ceil(((math.floor(t_max * 1000 + 1e-9)) / 1000 + 0.5) / 0.001 - 1e-9)
    assert default_episode_steps() == expected
    short = type(model)(
        priors=model.priors,
        means=model.means,
        covariances=model.covariances,
        metadata={**model.metadata, "time_range_s": [0.0, 10.0]},
    )
    save_model(short, tmp_path / "short.npz")
    assert default_episode_steps(tmp_path / "short.npz") == 10_500  # 10 s of reference + 0.5 s end hold, 1 ms ticks
    assert default_episode_steps(tmp_path / "missing.npz") is None


@pytest.mark.slow
def test_a_whole_default_episode_has_the_declared_length() -> None:
    env = gym.make(vicbench.ENV_IDS["nominal"], decision_every=50)
    env.reset(seed=0)
    done = False
    terminated = truncated = False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.low)
        done = terminated or truncated
    assert terminated, "the task ends by itself, before any time limit"
    assert len(env.unwrapped.episode_record().t) == gym.registry[vicbench.ENV_IDS["nominal"]].max_episode_steps
    env.close()


# -- named sweeps, the CLI, cosmetics ------------------------------------------------------------------


def test_sweeps_ship_in_the_package_and_resolve_by_name(tmp_path, monkeypatch) -> None:
    assert {"os_weights", "sponge_presets", "smoke"} <= set(builtin_sweeps())
    assert load_sweep("os_weights") == load_sweep(ROOT / "configs" / "sweeps" / "os_weights.yaml")
    monkeypatch.chdir(tmp_path)  # no configs/ folder here: a pip-only user
    assert load_sweep("os_weights").suite.name == "os_weights"
    with pytest.raises(ConfigError, match=r"no built-in sweep 'os_weight'.*built-ins: .*os_weights"):
        load_sweep("os_weight")
    with pytest.raises(ConfigError, match=r"file 'mine\.yaml' not found"):
        load_sweep("mine.yaml")


def test_python_dash_m_vicbench_is_the_command() -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-m", "vicbench", "--version"],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0 and proc.stdout.strip() == f"vicbench {vicbench.__version__}"


def test_the_title_names_what_the_command_line_changed() -> None:
    default = load_suite("default")
    assert changed_from_builtin(default) == []
    assert changed_from_builtin(default.replace(seeds=(0,), workers=1)) == ["seeds"]
    assert changed_from_builtin(load_suite("smoke").replace(conditions=("nominal",))) == ["conditions"]
    assert changed_from_builtin(default.replace(name="mine", seeds=(0,))) == []


def test_the_bar_shows_nothing_running_at_the_end() -> None:
    bar = EpisodeProgress(2, enabled=False)
    bar.set_running(2)
    bar.episode_done(True)
    assert bar.running == 1
    bar.episode_done(True)
    assert bar.running == 0
    bar.set_running(1)
    bar.close()
    assert bar.running == 0


def test_swept_values_print_short() -> None:
    assert _value_text(694.8506360015479) == "694.851"
    assert _value_text(np.float64(3200.0)) == "3200"
    assert _value_text(float("nan")) == "-" and _value_text(None) == "-"
    assert _value_text("stiff_pad") == "stiff_pad" and _value_text(2) == "2"
