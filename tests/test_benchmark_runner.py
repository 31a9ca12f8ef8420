"""The runner on the fake env: outputs, resume, determinism across workers, failing policies."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from fakes.cleaning_env import fake_env_ids

from vicbench.benchmark import (
    EPISODE_COLUMNS,
    PolicySpec,
    SuiteConfig,
    check_suite,
    read_episodes_csv,
    read_summary_csv,
    read_windows_csv,
    run_suite,
    write_report,
)
from vicbench.episode_record import EpisodeRecord
from vicbench.errors import ConfigError, DataFormatError

TIMING = ["wall_s", "ticks_per_s"]


def fake_suite(**changes) -> SuiteConfig:
    base = SuiteConfig(
        name="fake",
        policies=(PolicySpec("LS"), PolicySpec("HS"), PolicySpec("OS")),
        seeds=(0, 1),
        env_ids=fake_env_ids(),
        figures=False,
    )
    return base.replace(**changes)


def _table(run_dir: Path) -> pd.DataFrame:
    return read_episodes_csv(run_dir / "episodes.csv").drop(columns=TIMING)


class RaisingPolicy:
    """Raises at its 5th decision."""

    def __init__(self, env) -> None:
        self.calls = 0

    def reset(self, seed=None) -> None:
        self.calls = 0

    def act(self, obs):
        self.calls += 1
        if self.calls == 5:
            raise RuntimeError("diverged at decision 5")
        return np.full(3, 500.0)


class NaNPolicy(RaisingPolicy):
    def act(self, obs):
        return np.array([500.0, np.nan, 500.0])


class ShortPolicy(RaisingPolicy):
    def act(self, obs):
        return np.full(2, 500.0)


class BrokenInitPolicy:
    def __init__(self, env) -> None:
        raise ValueError("no weights file")


def test_sweep_writes_every_output_with_the_declared_schema(tmp_path: Path) -> None:
    result = run_suite(fake_suite(), tmp_path, progress=False)
    assert len(result.ran) == 12 and not result.skipped and not result.failed
    for key in result.ran:
        assert (tmp_path / "episodes" / f"{key}.json").is_file()
        rec = EpisodeRecord.load(tmp_path / "episodes" / f"{key}.npz")
        assert rec.steps > 0
        assert f"{rec.meta['policy']}__{rec.meta['condition']}__{rec.meta['seed']}" == key
        assert rec.meta["env"] == "fake"  # the env's own meta is kept
    df = read_episodes_csv(tmp_path / "episodes.csv")
    assert list(df.columns[: len(EPISODE_COLUMNS)]) == [c.name for c in EPISODE_COLUMNS]
    assert (df["status"] == "ok").all()
    assert {"stat_decisions", "stat_tank_active"} <= set(df.columns)  # OS reports its QP statistics
    summary = read_summary_csv(tmp_path / "summary.csv")
    assert list(zip(summary["policy"], summary["condition"], strict=True)) == [
        (p, c) for p in ("LS", "HS", "OS") for c in ("nominal", "disturbed")
    ]
    assert (summary["ok"] == 2).all()
    hs = summary.set_index(["policy", "condition"]).loc[("HS", "disturbed")]
    assert hs["safety_stop_mean"] == 1.0 and hs["completed_fraction_mean"] < 1.0
    md = (tmp_path / "summary.md").read_text()
    assert "| OS | nominal | 2/2 |" in md
    # Booleans print as counts: HS stops in both disturbed episodes, "2/2" under safety_stop, no "± ".
    header = next(line for line in md.splitlines() if line.startswith("| policy"))
    hs_row = next(line for line in md.splitlines() if line.startswith("| HS | disturbed"))
    cells = dict(zip(header.strip("|").split("|"), hs_row.strip("|").split("|"), strict=True))
    assert cells[" safety_stop "].strip() == "2/2"
    assert cells[" success "].strip() == "0/2"
    windows = read_windows_csv(tmp_path / "windows.csv")
    assert set(windows["condition"]) == {"disturbed"} and set(windows["name"]) == {"table_lift"}
    assert len(windows) == 6 and (windows["ticks"] > 0).all()
    config = (tmp_path / "config.json").read_text()
    assert '"gymnasium"' in config and '"policies"' in config


def test_interrupted_sweep_resumes_without_redoing_or_losing_episodes(tmp_path: Path) -> None:
    suite = fake_suite()
    run_dir = tmp_path / "run"
    seen: list[str] = []

    def stop_after_three(row) -> None:
        seen.append(f"{row['policy']}__{row['condition']}__{row['seed']}")
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_suite(suite, run_dir, progress=False, on_episode=stop_after_three)
    assert not (run_dir / "episodes.csv").exists()
    done = {p.stem for p in (run_dir / "episodes").glob("*.json")}
    assert done == set(seen)
    mtimes = {k: (run_dir / "episodes" / f"{k}.json").stat().st_mtime_ns for k in seen}

    result = run_suite(suite, run_dir, progress=False)
    assert sorted(result.skipped) == sorted(seen)
    assert len(result.ran) == 12 - 3 and not set(result.ran) & set(seen)
    assert {k: (run_dir / "episodes" / f"{k}.json").stat().st_mtime_ns for k in seen} == mtimes

    fresh = tmp_path / "fresh"
    run_suite(suite, fresh, progress=False)
    pd.testing.assert_frame_equal(_table(run_dir), _table(fresh))

    again = run_suite(suite, run_dir, progress=False)
    assert not again.ran and len(again.skipped) == 12


def test_changed_task_is_refused_in_the_same_folder_and_a_stale_episode_is_rerun(tmp_path: Path) -> None:
    suite = fake_suite(policies=(PolicySpec("LS"),), seeds=(0,), conditions=("nominal",))
    run_suite(suite, tmp_path, progress=False)
    changed = suite.replace(env_kwargs={"max_episode_seconds": 0.3})
    diff = r"\(folder -> now: env_kwargs\.max_episode_seconds: \(absent\) -> 0\.3\)"
    with pytest.raises(ConfigError, match=rf"different configuration {diff}"):
        run_suite(changed, tmp_path, progress=False)
    assert read_episodes_csv(tmp_path / "episodes.csv")["steps"].iloc[0] == 600  # untouched
    path = tmp_path / "episodes" / "LS__nominal__0.json"
    doc = json.loads(path.read_text())
    doc["fingerprint"] = "0" * 64  # an episode of another task under the same key: stale, not reused
    path.write_text(json.dumps(doc))
    result = run_suite(suite, tmp_path, progress=False)
    assert result.ran == ["LS__nominal__0"] and not result.skipped
    run_suite(changed, tmp_path / "other", progress=False)
    assert read_episodes_csv(tmp_path / "other" / "episodes.csv")["steps"].iloc[0] == 300


def test_results_do_not_depend_on_the_number_of_workers(tmp_path: Path) -> None:
    suite = fake_suite(policies=(PolicySpec("HS"), PolicySpec("OS")), seeds=(0, 1))
    run_suite(suite, tmp_path / "w1", workers=1, progress=False)
    run_suite(suite, tmp_path / "w2", workers=2, progress=False)
    a, b = _table(tmp_path / "w1"), _table(tmp_path / "w2")
    pd.testing.assert_frame_equal(a, b)
    assert a["force_rmse_z"].nunique() > 1  # seeds do differ: the comparison is not vacuous
    ra = EpisodeRecord.load(tmp_path / "w1" / "episodes" / "OS__disturbed__1.npz")
    rb = EpisodeRecord.load(tmp_path / "w2" / "episodes" / "OS__disturbed__1.npz")
    np.testing.assert_array_equal(ra.force_true, rb.force_true)
    np.testing.assert_array_equal(ra.stiffness, rb.stiffness)


def test_bad_policies_fail_their_own_episodes_and_the_sweep_goes_on(tmp_path: Path) -> None:
    mod = "test_benchmark_runner"
    policies = (
        PolicySpec("LS"),
        PolicySpec(f"{mod}:RaisingPolicy"),
        PolicySpec(f"{mod}:NaNPolicy"),
        PolicySpec(f"{mod}:ShortPolicy"),
        PolicySpec(f"{mod}:BrokenInitPolicy"),
        PolicySpec("OS", {"gain": 2.0}, label="OSbad"),
    )
    result = run_suite(fake_suite(policies=policies, seeds=(0,), conditions=("nominal",)), tmp_path, progress=False)
    df = read_episodes_csv(tmp_path / "episodes.csv").set_index("policy")
    assert df.loc["LS", "status"] == "ok"
    expected = {
        "RaisingPolicy": "act raised RuntimeError: diverged at decision 5",
        "NaNPolicy": "act returned non-finite stiffness",
        "ShortPolicy": "act returned shape (2,), expected (3,)",
        "BrokenInitPolicy": "construction failed (ValueError: no weights file)",
        "OSbad": "OS: unknown parameter(s) ['gain']",
    }
    for label, message in expected.items():
        assert df.loc[label, "status"] == "policy_error"
        assert message in df.loc[label, "error"]
        assert pd.isna(df.loc[label, "force_rmse_z"])
    assert df.loc["RaisingPolicy", "decisions"] == 4
    assert len(result.failed) == 5
    assert not (tmp_path / "episodes" / "NaNPolicy__nominal__0.npz").exists()
    md = (tmp_path / "summary.md").read_text()
    assert "## Failed episodes" in md and "diverged at decision 5" in md
    suite = fake_suite(policies=policies, seeds=(0,), conditions=("nominal",))
    assert run_suite(suite, tmp_path, progress=False, report=False).ran == []
    retried = run_suite(suite, tmp_path, progress=False, report=False, retry_failed=True)
    assert sorted(retried.ran) == sorted(result.failed)


def test_environment_failures_are_env_errors(tmp_path: Path) -> None:
    suite = fake_suite(policies=(PolicySpec("LS"),), seeds=(0,), conditions=("nominal",), env_kwargs={"bogus": 1})
    run_suite(suite, tmp_path, progress=False)
    row = read_episodes_csv(tmp_path / "episodes.csv").iloc[0]
    assert row["status"] == "env_error" and "bogus" in row["error"]


def test_suite_check_fails_fast_on_unknown_env_ids_and_policies(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="env id 'vicbench_test/Nope-v0' is not registered"):
        check_suite(fake_suite(env_ids={"nominal": "vicbench_test/Nope-v0"}))
    with pytest.raises(ConfigError, match="unknown policy 'XS'"):
        run_suite(fake_suite(policies=(PolicySpec("XS"),)), tmp_path, progress=False)
    assert not (tmp_path / "episodes").exists()


def test_report_rerenders_from_saved_files_with_figures(tmp_path: Path) -> None:
    suite = fake_suite(policies=(PolicySpec("HS"),), seeds=(0,))
    run_suite(suite, tmp_path, progress=False)
    before = (tmp_path / "summary.csv").read_text()
    for name in ("episodes.csv", "summary.csv", "summary.md"):
        (tmp_path / name).unlink()
    report = write_report(tmp_path, figures=True)
    assert (tmp_path / "summary.csv").read_text() == before
    pngs = sorted(p.name for p in (tmp_path / "figures").glob("*.png"))
    assert pngs == ["HS__disturbed.png", "HS__nominal.png", "summary.png"]
    assert (tmp_path / "figures" / "HS__nominal.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not report.missing


def test_tables_are_validated_on_load(tmp_path: Path) -> None:
    run_suite(fake_suite(policies=(PolicySpec("LS"),), seeds=(0,)), tmp_path, progress=False)
    df = pd.read_csv(tmp_path / "episodes.csv")
    df.drop(columns=["force_rmse_z"]).to_csv(tmp_path / "a.csv", index=False)
    with pytest.raises(DataFormatError, match=r"missing column\(s\) \['force_rmse_z'\]"):
        read_episodes_csv(tmp_path / "a.csv")
    df.assign(status="great").to_csv(tmp_path / "b.csv", index=False)
    with pytest.raises(DataFormatError, match="unknown status value"):
        read_episodes_csv(tmp_path / "b.csv")
    df.assign(extra=1).to_csv(tmp_path / "c.csv", index=False)
    with pytest.raises(DataFormatError, match="unknown column"):
        read_episodes_csv(tmp_path / "c.csv")
    df.assign(steps="many").to_csv(tmp_path / "d.csv", index=False)
    with pytest.raises(DataFormatError, match="column 'steps' is not of kind int"):
        read_episodes_csv(tmp_path / "d.csv")
    with pytest.raises(DataFormatError, match="no finished episode"):
        write_report(tmp_path / "episodes")
