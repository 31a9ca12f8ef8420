"""Every example of the README and docs/ runs: each Python block, each command of each shell block.

Python blocks run as written, in a fresh interpreter, in a temporary folder (a block whose first line is
``# path/to/file.py`` is a file the page's commands use: it is written there first). Shell commands are
the lines of the ``bash`` blocks; :data:`COMMANDS` says how each one is exercised: run as written, run
with cheap overrides (short episodes, fewer steps, a smaller sweep: said next to it), or checked where
something else runs it (CI's own command). A command in the docs that is not in :data:`COMMANDS`, or one
listed there that left the docs, fails :func:`test_every_shell_command_is_exercised`. Commands run with
the interpreter running the tests (``vicbench`` is ``python -P -c 'vicbench.cli.main()'`` with the
source tree on ``PYTHONPATH``: like the console script, the working directory is not on ``sys.path``).
"""

from __future__ import annotations

import os
import re
import shlex
import socket
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.DOTALL | re.MULTILINE)
FILE_HEADER = re.compile(r"^# ([\w./-]+\.py)\n")
TIMEOUT_S = 1800
SHORT = ["--env-kwarg", "max_episode_seconds=0.3", "--no-progress"]
"""Overrides for benchmark runs: 0.3 s episodes (the full task is 62.6 s)."""


def _blocks(lang: str) -> list[tuple[Path, int, str]]:
    out = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for m in FENCE.finditer(text):
            if m.group(1) == lang:
                out.append((page, text.count("\n", 0, m.start()) + 1, m.group(2)))
    return out


def _files_of(page: Path) -> dict[str, str]:
    """``# path.py`` blocks of ``page``: relative path -> content."""
    files = {}
    for p, _, code in _blocks("python"):
        m = FILE_HEADER.match(code)
        if p == page and m:
            files[m.group(1)] = code
    return files


def _commands() -> list[str]:
    """Every command of every bash block (comments and blank lines dropped, trailing ``# ...`` stripped)."""
    out = []
    for _, _, code in _blocks("bash"):
        for line in code.splitlines():
            line = re.sub(r"\s+#\s.*$", "", line).strip()
            if line and not line.startswith("#"):
                out.append(line)
    return out


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONSTARTUP",)}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    env["MPLBACKEND"] = "Agg"
    return env


VICBENCH = [sys.executable, "-P", "-c", "import sys; from vicbench.cli import main; sys.exit(main(sys.argv[1:]))"]
"""``vicbench`` as its console script runs it: the working directory is not on ``sys.path``."""


def _argv(command: str) -> list[str]:
    words = shlex.split(command)
    if words[0] == "vicbench":
        return [*VICBENCH, *words[1:]]
    if words[:2] == ["python", "-m"]:
        return [sys.executable, "-P", *words[1:]]
    if words[0] == "python":  # a script of the repository, run from wherever the test runs the command
        script = str(ROOT / words[1]) if words[1].startswith("experiments/") else words[1]
        return [sys.executable, script, *words[2:]]
    raise AssertionError(f"no rule to run {command!r}")


def _run(argv: list[str], cwd: Path, *, timeout: float = TIMEOUT_S) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(argv, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=timeout, check=False)
    assert proc.returncode == 0, f"{shlex.join(argv)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


@dataclass(frozen=True)
class Exercise:
    """How a documented command is exercised: ``how`` is "run", "override" or "elsewhere"."""

    how: str
    extra: tuple[str, ...] = ()
    note: str = ""


CI_NOTE = "CI runs the README's test command (.ci/run; test_paper_scenarios checks they are the same)"
COMMANDS: dict[str, Exercise] = {
    "python3 -m venv .venv && .venv/bin/pip install . && .venv/bin/vicbench run": Exercise(
        "elsewhere", note="`vicbench run` with 0.3 s episodes: test_the_benchmark_command; the install: " + CI_NOTE
    ),
    'python3 -m venv .venv && .venv/bin/pip install torch==2.13.0 ".[test,rl,qp-backends,ray]" && .venv/bin/pytest': (
        Exercise("elsewhere", note=CI_NOTE)
    ),
    "source .venv/bin/activate": Exercise("elsewhere", note="test_activating_the_venv"),
    "vicbench run --seeds 1 --out runs/teaser": Exercise(
        "override", ("--conditions", "nominal", "--env-kwarg", "max_episode_seconds=2.0", "--no-progress")
    ),
    "python experiments/plot_teaser.py --run runs/teaser --out docs/figures/teaser.png": Exercise(
        "elsewhere", note="test_the_teaser_figure (into a temporary file, over 2 s episodes)"
    ),
    "vicbench run --policies LS,HS,OS,mypkg.mod:MyPolicy": Exercise("elsewhere", note="test_a_plug_in_from_cwd"),
    "vicbench run --policies OS,mypkg/mod.py:MyPolicy --conditions nominal --seeds 1": Exercise(
        "elsewhere", note="test_a_plug_in_from_cwd"
    ),
    "vicbench list": Exercise("run"),
    "vicbench run --suite smoke --out runs/smoke": Exercise("override", tuple(SHORT)),
    "vicbench run --sweep smoke --out runs/sweep_smoke": Exercise("run", ("--no-progress",)),
    "python -m vicbench report runs/smoke": Exercise("run"),
    "ray start --head --port=6379 --num-cpus=8": Exercise("elsewhere", note="test_the_ray_cluster_commands"),
    "ray start --address=HEAD_IP:6379 --num-cpus=8": Exercise("elsewhere", note="test_the_ray_cluster_commands"),
    "vicbench run --backend ray --address HEAD_IP:6379 --sweep os_weights --out runs/os_weights": Exercise(
        "elsewhere", note="test_the_ray_cluster_commands"
    ),
    "ray stop": Exercise(
        "elsewhere",
        note="not run: it stops every Ray process of the machine; test_the_ray_cluster_commands ends its own nodes",
    ),
    "vicbench teach --out demos": Exercise("elsewhere", note="test_teach_learn_and_plot_the_reference"),
    "vicbench learn demos --out model.npz": Exercise("elsewhere", note="test_teach_learn_and_plot_the_reference"),
    "python experiments/plot_reference.py --demos demos --model model.npz --out reference.png": Exercise(
        "elsewhere", note="test_teach_learn_and_plot_the_reference"
    ),
    "python experiments/teaching_sensitivity.py --out runs/teaching_sensitivity --draws 4 --rel 1e-12 1e-9": Exercise(
        "elsewhere", note="test_teach_learn_and_plot_the_reference (one demonstration, one draw)"
    ),
    "vicbench tune --policy OS --condition random --trials 12 --seeds 4 --out runs/tune_os --episode-seconds 20 "
    "--workers 2": Exercise(
        "elsewhere", note="test_tuning.py::test_tune_end_to_end_... (3 trials of one 2 s episode, 1 held-out seed)"
    ),
    "vicbench tune --policy press_harder.py:PressHarder --condition nominal --trials 12 --seeds 2 --out runs/tune_ph": (
        Exercise("elsewhere", note="test_tuning.py::test_the_plugin_example_of_the_docs_tunes (2 trials, 2 s)")
    ),
    (
        "vicbench train --algo ppo --condition random --steps 1000000 --seed 2 --envs 2 --out runs/rl_long/ppo-s2 "
        "--eval-every 50000 --eval-episodes 5 --eval-conditions nominal,disturbed,random --checkpoint-every 10000 "
        "--n-steps 1024 --eval-workers 2"
    ): Exercise("elsewhere", note="test_the_training_command"),
}


def test_the_readme_is_a_front_page() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 200
    examples = [code for page, _, code in _blocks("python") if page.name == "README.md"]
    assert examples and len(examples[0].splitlines()) <= 10, "the README's example has at most 10 lines"
    for page in ("environments", "contact", "benchmark", "policies", "performance"):
        assert f"(docs/{page}.md)" in readme, f"the README links docs/{page}.md"
    figure = re.search(r"!\[[^\]]*\]\(([^)]+\.png)\)", readme)
    assert figure and (ROOT / figure.group(1)).is_file(), "the results teaser has a figure"


def test_every_shell_command_is_exercised() -> None:
    documented = set(_commands())
    assert documented, "the scan finds the docs' shell commands"
    assert documented - COMMANDS.keys() == set(), "documented but not exercised: add them to COMMANDS"
    assert COMMANDS.keys() - documented == set(), "exercised but no longer documented: remove them from COMMANDS"


def test_the_scan_finds_python_blocks_and_files() -> None:
    scripts = [code for _, _, code in _blocks("python") if not FILE_HEADER.match(code)]
    assert len(scripts) >= 4
    assert "mypkg/mod.py" in _files_of(ROOT / "docs/policies.md")
    assert _commands().count("vicbench list") == 1


@pytest.mark.parametrize(
    ("page", "line", "code"),
    [b for b in _blocks("python") if not FILE_HEADER.match(b[2])],
    ids=lambda v: v.name if isinstance(v, Path) else (str(v) if isinstance(v, int) else ""),
)
def test_python_block_runs(page: Path, line: int, code: str, tmp_path: Path) -> None:
    for rel, content in _files_of(page).items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(content)
    _run([sys.executable, "-c", code], tmp_path)


@pytest.fixture(scope="module")
def workdir() -> Path:
    """One folder for the commands that build on each other (a run, then its report)."""
    with tempfile.TemporaryDirectory(prefix="vicbench_docs_") as d:
        yield Path(d)


@pytest.mark.parametrize(
    "command", [c for c, e in COMMANDS.items() if e.how in ("run", "override")], ids=lambda c: c[:60]
)
def test_documented_command(command: str, workdir: Path) -> None:
    exercise = COMMANDS[command]
    proc = _run([*_argv(command), *exercise.extra], workdir)
    if command == "vicbench list":
        assert "sweeps:" in proc.stdout and "os_weights" in proc.stdout and "smoke" in proc.stdout
    if "--out" in command:
        out = workdir / shlex.split(command)[shlex.split(command).index("--out") + 1]
        assert (out / "episodes.csv").is_file()
    if command.startswith("python -m vicbench report"):
        assert "Benchmark summary: smoke (changed: env_kwargs)" in proc.stdout


def test_the_benchmark_command(tmp_path: Path) -> None:
    """The README's ``vicbench run`` (default suite) with 0.3 s episodes and one seed."""
    proc = _run([*VICBENCH, "run", "--seeds", "1", "--out", "run", *SHORT], tmp_path)
    assert "Benchmark summary: default (changed: seeds, env_kwargs)" in proc.stdout
    assert "running=1" not in proc.stderr


def test_activating_the_venv(tmp_path: Path) -> None:
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(tmp_path / ".venv")], check=True)
    found = subprocess.run(
        ["bash", "-c", "source .venv/bin/activate && command -v python"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    )
    assert Path(found.stdout.strip()).parent == tmp_path / ".venv" / "bin"


def test_the_teaser_figure(workdir: Path, tmp_path: Path) -> None:
    run = "vicbench run --seeds 1 --out runs/teaser"
    if not (workdir / "runs" / "teaser" / "episodes.csv").is_file():
        _run([*_argv(run), *COMMANDS[run].extra], workdir)
    out = tmp_path / "teaser.png"  # not the repository's figure
    argv = _argv("python experiments/plot_teaser.py --run runs/teaser --out docs/figures/teaser.png")
    argv[argv.index("--out") + 1] = str(out)
    _run([*argv, "--seconds", "2"], workdir)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_plug_in_from_cwd(tmp_path: Path) -> None:
    """Both plug-in forms, from the folder holding ``mypkg/`` (the module form finds it as ``python -m`` would)."""
    for rel, content in _files_of(ROOT / "docs/policies.md").items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(content)
    module_form = "vicbench run --policies LS,HS,OS,mypkg.mod:MyPolicy"
    extra = ["--seeds", "1", "--conditions", "nominal", "--workers", "2", "--out", "a", *SHORT]
    proc = _run([*_argv(module_form), *extra], tmp_path)
    assert "mypkg.mod:MyPolicy" in proc.stdout or "MyPolicy" in proc.stdout
    file_form = "vicbench run --policies OS,mypkg/mod.py:MyPolicy --conditions nominal --seeds 1"
    proc = _run([*_argv(file_form), "--out", "b", *SHORT], tmp_path)
    assert "0 failed" in proc.stderr


def test_the_sweep_block_is_the_shipped_file() -> None:
    (block,) = [code for page, _, code in _blocks("yaml") if page == ROOT / "docs/benchmark.md"]
    shipped = yaml.safe_load((ROOT / "configs" / "sweeps" / "os_weights.yaml").read_text())
    shipped.pop("description")
    assert yaml.safe_load(block) == shipped


def test_the_entry_point_block_is_valid_toml() -> None:
    (block,) = [code for _, _, code in _blocks("toml")]
    eps = tomllib.loads(block)["project"]["entry-points"]["vicbench.policies"]
    assert eps == {"MyPolicy": "mypkg.mod:MyPolicy"}


@pytest.mark.slow
def test_teach_learn_and_plot_the_reference(tmp_path: Path) -> None:
    """The teaching commands with one demonstration and a fixed K = 4 (three and the K search: minutes)."""
    _run([*_argv("vicbench teach --out demos"), "--demos", "1"], tmp_path)
    _run([*_argv("vicbench learn demos --out model.npz"), "--n-components", "4"], tmp_path)
    _run(_argv("python experiments/plot_reference.py --demos demos --model model.npz --out reference.png"), tmp_path)
    assert (tmp_path / "reference.png").stat().st_size > 1000
    sensitivity = (
        "python experiments/teaching_sensitivity.py --out runs/teaching_sensitivity --draws 4 --rel 1e-12 1e-9"
    )
    argv = _argv(sensitivity)
    argv[argv.index("--draws") + 1] = "1"
    proc = _run([*argv, "--demos", "demos"], tmp_path)
    assert proc.stdout.splitlines()[-1].startswith("RESULT {")


@pytest.mark.slow
def test_the_training_command(tmp_path: Path) -> None:
    """``vicbench train`` as documented (the shipped PPO's command), 40 decisions instead of 1 000 000, 20-decision
    rollouts, 0.4 s episodes, one process, one evaluation episode."""
    pytest.importorskip("stable_baselines3")
    command = next(c for c in COMMANDS if c.startswith("vicbench train"))
    words = shlex.split(command)
    cheap = {
        "--steps": "40",
        "--envs": "1",
        "--eval-every": "40",
        "--eval-episodes": "1",
        "--checkpoint-every": "20",
        "--n-steps": "20",
        "--eval-workers": "1",
        "--out": "rl",
    }
    for flag, value in cheap.items():
        words[words.index(flag) + 1] = value
    extra = ["--batch-size", "20", "--episode-seconds", "0.4", "--eval-seconds", "0.2", "--no-progress"]
    _run([*_argv(shlex.join(words)), *extra], tmp_path)
    assert (tmp_path / "rl" / "model.zip").is_file()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow
def test_the_ray_cluster_commands(tmp_path: Path) -> None:
    """A head and a worker node on this machine (2 CPUs, their own ports and temp folder), the sweep run on them.

    Overrides: ``--num-cpus=1`` per node, a free port, ``--block`` so the test owns the nodes' processes and
    ends them itself (``ray stop`` would stop every Ray process of the machine), and the built-in ``smoke``
    sweep (3 short episodes) instead of ``os_weights`` (80 episodes).
    """
    pytest.importorskip("ray")
    ray_bin = Path(sys.executable).with_name("ray")
    port = _free_port()
    temp = Path(tempfile.mkdtemp(prefix="r", dir="/tmp"))  # Ray's socket paths must stay short
    common = ["--num-cpus=1", "--block", "--include-dashboard=false", "--disable-usage-stats"]
    nodes = []
    try:
        nodes.append(
            subprocess.Popen(
                [str(ray_bin), "start", "--head", f"--port={port}", f"--temp-dir={temp}", *common],
                env=_env(),
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        address = f"127.0.0.1:{port}"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(1)
        nodes.append(
            subprocess.Popen(
                [str(ray_bin), "start", f"--address={address}", *common],
                env=_env(),
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        command = "vicbench run --backend ray --address HEAD_IP:6379 --sweep os_weights --out runs/os_weights"
        argv = _argv(command.replace("HEAD_IP:6379", address).replace("os_weights --out", "smoke --out"))
        proc = _run([*argv, "--no-progress"], tmp_path, timeout=900)
        assert "3 episode(s) run" in proc.stderr
    finally:
        for node in reversed(nodes):
            os.killpg(node.pid, 15)
        for node in nodes:
            try:
                node.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(node.pid, 9)
