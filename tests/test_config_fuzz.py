"""Fuzz over suite and sweep YAML (keys, values, anchors, sizes): only named errors, within bounded memory.

Each property runs in a child process whose address space is capped (``resource.setrlimit(RLIMIT_AS)``,
512 MB beyond what the imports took): a document that expanded without bound would end in a
``MemoryError``, which the property reports as a failure like any other exception that is not a
:class:`~vicbench.errors.VicbenchError` (``ConfigError``, ``DataFormatError``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

CHILD = textwrap.dedent(
    r"""
    import os, resource, sys, tempfile
    sys.path.insert(0, os.path.join({root!r}, "tests"))
    import yaml
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from vicbench.benchmark.episode_task import suite_tasks
    from vicbench.benchmark.suite import load_suite
    from vicbench.benchmark.sweep import load_sweep
    from vicbench.benchmark.sweep.plan import expand_sweep
    from vicbench.errors import VicbenchError

    KIND = {kind!r}
    EXAMPLES = {examples}
    with open("/proc/self/statm") as fh:
        start = int(fh.read().split()[0]) * resource.getpagesize()
    cap = start + 512 * 2**20
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))

    SUITE_KEYS = ["name", "description", "policies", "conditions", "seeds", "env_kwargs", "condition_kwargs",
                  "env_ids", "workers", "start_method", "max_decisions", "figures", "max_episodes"]
    SWEEP_KEYS = ["base", "grid", "random", "program", "disturbance_conditions", "figure"]
    JUNK_KEYS = ["gird", "seeds ", "x/../y", "", "0", "<<"]
    AXES = ["policy.OS.Q", "policy.OS.k_max", "policy.LS.k", "policy.OS+shield.R", "policy.XX.Q", "env.qp.eps",
            "env.dt", "env.scene.sponge.preset", "kwarg.decision_every", "kwarg.max_episode_seconds",
            "kwarg.params", "kwarg.reference", "kwarg.nope", "disturbance.1_slow_lift.amplitude",
            "disturbance.0.t0", "disturbance.9_quake.amplitude", "nowhere.x", "kwarg.x/../../ESCAPE"]
    STRINGS = ["LS", "HS", "OS", "OS+shield", "RL", "nominal", "disturbed", "random", "storm", "smoke",
               "/dev/zero", "/etc/passwd", "nope.py:Cls", "mod:Cls", "sponge", "uniform", "", "é"]

    scalars = st.one_of(
        st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.integers(-3, 30),
        st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(STRINGS), st.text(max_size=8),
    )
    values = st.recursive(
        scalars,
        lambda inner: st.one_of(
            st.lists(inner, max_size=6), st.dictionaries(st.sampled_from(STRINGS), inner, max_size=4)
        ),
        max_leaves=20,
    )
    policies = st.lists(
        st.one_of(st.sampled_from(STRINGS), st.fixed_dictionaries({{"name": st.sampled_from(STRINGS)}},
                  optional={{"params": st.dictionaries(st.sampled_from(["Q", "k", "solver", "path"]), values,
                  max_size=2), "label": st.sampled_from(STRINGS)}})),
        max_size=4,
    )
    grid = st.dictionaries(st.sampled_from(AXES), st.one_of(st.lists(scalars, max_size=40), values), max_size=8)
    random_block = st.fixed_dictionaries(
        {{}},
        optional={{
            "seed": st.one_of(st.integers(-5, 2**64), values),
            "draws": st.one_of(st.integers(-5, 10**12), values),
            "params": st.dictionaries(st.sampled_from(AXES), st.one_of(
                st.fixed_dictionaries({{"uniform": st.lists(scalars, max_size=3)}}),
                st.fixed_dictionaries({{"randint": st.lists(st.integers(-10, 10**9), max_size=3)}}),
                st.fixed_dictionaries({{"choice": st.lists(scalars, max_size=5)}}),
                values), max_size=4),
        }},
    )
    special = {{
        "policies": policies, "conditions": st.lists(st.sampled_from(STRINGS), max_size=4),
        "seeds": st.one_of(st.integers(-2, 10**6), st.lists(st.integers(-(2**64), 2**64), max_size=20), values),
        "grid": grid, "random": random_block, "max_episodes": st.one_of(st.integers(-1, 10**7), values),
    }}
    keys = SUITE_KEYS + (SWEEP_KEYS if KIND == "sweep" else []) + JUNK_KEYS

    @st.composite
    def documents(draw):
        # a valid document, then up to three of its keys replaced by fuzzed values (so that the checks past
        # the first one are reached too)
        doc = {{"policies": ["OS", "LS"], "conditions": ["nominal", "disturbed"], "seeds": 2}}
        if KIND == "sweep":
            doc["grid"] = {{"policy.OS.Q": [800.0, 3200.0], "env.qp.eps": [0.3, 0.4]}}
        if draw(st.booleans()):
            from fakes.cleaning_env import fake_env_ids

            doc["env_ids"] = fake_env_ids()
        for key in draw(st.lists(st.sampled_from(keys), max_size=2, unique=True)):
            doc[key] = draw(special.get(key, values))
        text = yaml.safe_dump(doc, allow_unicode=True)
        twist = draw(st.sampled_from(["", "", "", "", "laughs", "laughs", "twice", "deep", "anchors", "tab", "bytes"]))
        if twist == "laughs":
            levels = draw(st.integers(2, 9))
            items = ['&l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
            items += [f"&l{{i}} [" + ", ".join([f"*l{{i - 1}}"] * 9) + "]" for i in range(1, levels)]
            where = draw(st.sampled_from(["env_kwargs", "description", *keys]))
            block = "[" + ", ".join(items) + "]"
            text += f"env_kwargs: {{{{junk: {{block}}}}}}\n" if where == "env_kwargs" else f"{{where}}: {{block}}\n"
        elif twist == "twice" and doc:
            key = next(iter(doc))
            text += yaml.safe_dump({{key: draw(values)}}, allow_unicode=True)
        elif twist == "deep":
            depth = draw(st.integers(1, 200))
            text += "env_kwargs: " + "[" * depth + "]" * depth + "\n"
        elif twist == "anchors":
            text = "anchor: &a " + yaml.safe_dump(draw(values), default_flow_style=True).strip() + "\n" + text
            text += "seeds: *a\n"
        elif twist == "tab":
            text += "\tseeds: 1\n"
        data = text.encode("utf-8")
        if twist == "bytes":
            data += draw(st.binary(max_size=16))
        return data

    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(documents())
    def check(data):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "doc.yaml")
            with open(path, "wb") as fh:
                fh.write(data)
            try:
                if KIND == "suite":
                    suite_tasks(load_suite(path))
                else:
                    expand_sweep(load_sweep(path))
                OUTCOMES["built"] += 1
            except VicbenchError:
                OUTCOMES["named"] += 1

    OUTCOMES = {{"built": 0, "named": 0}}
    check()
    print("FUZZ-OK", OUTCOMES)
    """
)


@pytest.mark.parametrize("kind", ["suite", "sweep"])
def test_fuzzed_yaml_gives_only_named_errors_within_bounded_memory(kind):
    code = CHILD.format(root=str(ROOT), kind=kind, examples=60)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0 and "FUZZ-OK" in proc.stdout, (proc.stdout + proc.stderr)[-4000:]
