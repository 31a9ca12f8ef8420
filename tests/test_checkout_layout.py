"""A clone's root is a working place: ``import vicbench`` there finds the whole package (no shadowing)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_PROBE = """
import vicbench, vicbench.envs, vicbench.assets, vicbench.configs
from importlib.resources import files
import gymnasium as gym
print(vicbench.__file__)
print(files('vicbench.assets').joinpath('moca_scene.xml').is_file())
print(files('vicbench.configs.suites').joinpath('default.yaml').is_file())
print('vicbench/TableCleaning-v0' in gym.registry)
"""


def test_the_source_tree_is_a_complete_package_from_the_clone_root():
    # The clone's root first on the path, as `python -c` or `python -m` from the root put it.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    res = subprocess.run([sys.executable, "-c", _PROBE], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    where, scene, suite, registered = res.stdout.split()
    assert Path(where).resolve() == ROOT / "vicbench" / "__init__.py"
    assert (scene, suite, registered) == ("True", "True", "True")


def test_the_subpackage_links_point_at_the_top_level_folders():
    for name in ("envs", "assets", "configs"):
        link = ROOT / "vicbench" / name
        assert link.is_symlink(), f"vicbench/{name} must be a committed link to ../{name}"
        assert link.resolve() == (ROOT / name).resolve()


def test_pyproject_installs_every_subpackage_of_the_source_tree():
    import tomllib

    declared = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for init in (ROOT / "vicbench").glob("**/__init__.py")  # follows the committed links
        if "__pycache__" not in init.parts
    }
    for name in ("envs", "assets", "configs"):  # glob does not descend into links: add their subpackages
        found |= {
            ".".join(("vicbench", name, *init.parent.relative_to(ROOT / name).parts))
            for init in (ROOT / name).glob("**/__init__.py")
            if "__pycache__" not in init.parts
        }
    assert found == declared, (
        f"in the tree, not installed: {sorted(found - declared)}; declared, absent: {sorted(declared - found)}"
    )
