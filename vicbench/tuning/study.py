"""``vicbench tune``: Bayesian optimisation (Optuna's TPE) of a policy's declared parameters, resumably.

The study folder ``DIR``:

* ``tune.json`` - the configuration (:class:`~vicbench.tuning.config.TuneConfig`); a rerun with another
  configuration on the same folder is refused, naming every difference (``--trials``, ``--workers`` and
  ``--backend`` may change: more trials extend a finished tune);
* ``study.db`` - the Optuna study (SQLite storage): every trial, its parameters, value and state;
* ``trials/<digest>/`` - each trial's small suite, an ordinary run folder (resumable episode by episode),
  named by the digest of the policy parameters it ran;
* ``trials.csv``, ``best_params.yaml``, ``history.png`` - rewritten (atomically) after every trial;
* ``heldout/`` - the final comparison on held-out seeds (:mod:`vicbench.tuning.heldout`).

The first trial is the policy's own parameters (the declared defaults: for OS the paper's weights), so the
baseline's training score is in ``trials.csv`` and the best trial is never worse than it on training seeds.
Killed (SIGKILL included) and rerun with the same command, a tune goes on where it stopped: the trial that
was running is finished with the parameters it had drawn (its finished episodes are kept), then new trials
are drawn until ``--trials`` have finished. The folder is locked while a tune owns it.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vicbench import __version__
from vicbench.benchmark.dependencies import dependency_digests
from vicbench.benchmark.run_folder import LOCK_FILE, lock_run_folder
from vicbench.benchmark.runner import run_suite
from vicbench.benchmark.schema import read_episodes_csv
from vicbench.errors import ConfigError
from vicbench.io_atomic import atomic_write_bytes, atomic_write_text, to_jsonable
from vicbench.tuning.config import TuneConfig, tune_differences
from vicbench.tuning.objective import TrialScore, score_trial
from vicbench.tuning.space import SearchSpace, compose_params, params_digest

__all__ = ["STUDY_NAME", "TuneResult", "best_params_path", "run_tune"]

STUDY_NAME: str = "vicbench-tune"
CONFIG_FILE = "tune.json"
_FORMAT = "vicbench.tune_config"


def _optuna() -> Any:
    try:
        import optuna
    except ImportError as exc:  # pragma: no cover - optuna is in the environment
        raise ConfigError("vicbench tune needs Optuna: pip install 'vicbench[tune]' (or optuna)") from exc
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def best_params_path(out: str | Path) -> Path:
    """``DIR/best_params.yaml``."""
    return Path(out) / "best_params.yaml"


@dataclass
class TuneResult:
    """What :func:`run_tune` did.

    Attributes:
        out: the study folder.
        finished: trials finished (complete or failed) in the study.
        ran: trials run (or finished after an interruption) by this call.
        failed: failed trials in the study.
        best_value: the best objective (``nan`` if no trial completed).
        best_params: the best trial's policy parameters (the mapping in ``best_params.yaml``).
        best_trial: its number (-1 if none).
        baseline_value: the objective of the policy's own parameters (``nan`` if not run).
        heldout: the held-out comparison (``None`` if skipped).
    """

    out: Path
    finished: int
    ran: int
    failed: int
    best_value: float
    best_params: dict[str, Any]
    best_trial: int
    baseline_value: float
    heldout: Any = None


def _inputs(config: TuneConfig) -> dict[str, str]:
    digests = dependency_digests(config.policy_params, policy_name=config.policy)
    return {**digests, "vicbench": __version__}


def _document(config: TuneConfig) -> dict[str, Any]:
    return {"format": _FORMAT, "config": config.to_dict(), "inputs": _inputs(config)}


def _check_folder(out: Path, doc: dict[str, Any]) -> bool:
    """Refuse a file, a stranger's folder or another configuration's study; True if a study is there."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {str(out)!r} is an existing file, not a study folder; choose another --out")
    if not out.is_dir():
        return False
    entries = {p.name for p in out.iterdir()}
    if not entries or entries == {LOCK_FILE}:
        return False
    path = out / CONFIG_FILE
    stored: Any = None
    if path.is_file():
        with contextlib.suppress(OSError, ValueError):
            stored = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(stored, dict) or stored.get("format") != _FORMAT:
        raise ConfigError(
            f"--out: {str(out)!r} is a non-empty folder that is not a vicbench tune folder (no {CONFIG_FILE}; "
            f"it holds {', '.join(sorted(entries)[:5])}); nothing was written: choose an empty or new folder"
        )
    diffs = tune_differences(stored.get("config") or {}, doc["config"])
    diffs += [f"inputs.{d}" for d in tune_differences(stored.get("inputs") or {}, doc["inputs"])]
    if diffs:
        raise ConfigError(
            f"--out: {str(out)!r} holds a tune of a different configuration ({'; '.join(diffs)}); a study folder "
            "never mixes configurations: use another --out (only --trials, --workers and --backend may change)"
        )
    return True


@contextlib.contextmanager
def _claim(out: Path, config: TuneConfig) -> Iterator[None]:
    doc = _document(config)
    _check_folder(out, doc)
    with lock_run_folder(out):
        if not _check_folder(out, doc):
            atomic_write_text(out / CONFIG_FILE, json.dumps(doc, indent=2, sort_keys=True) + "\n")
        yield


def _load_study(out: Path, config: TuneConfig, n_existing: int | None = None) -> Any:
    optuna = _optuna()
    storage = optuna.storages.RDBStorage(
        f"sqlite:///{(out / 'study.db').resolve()}", engine_kwargs={"connect_args": {"timeout": 60}}
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        study = optuna.create_study(storage=storage, study_name=STUDY_NAME, direction="minimize", load_if_exists=True)
        n = len(study.get_trials(deepcopy=False))
        study.sampler = optuna.samplers.TPESampler(
            seed=config.sampler_seed + n, n_startup_trials=config.startup_trials + 1, multivariate=True
        )
    return study


def _states() -> Any:
    return _optuna().trial.TrialState


def _finished(study: Any) -> list[Any]:
    ts = _states()
    return [t for t in study.get_trials(deepcopy=False) if t.state in (ts.COMPLETE, ts.FAIL)]


def _evaluate(
    config: TuneConfig,
    space: SearchSpace,
    values: dict[str, float],
    out: Path,
    workers: int,
    backend: Any,
    on_episode: Callable[[dict[str, Any]], None] | None,
) -> tuple[dict[str, Any], TrialScore | str]:
    """Run one trial's suite; its parameter mapping and score (or the failure message)."""
    params = compose_params(space, values, config.policy_params)
    run_dir = out / "trials" / params_digest(params)
    suite = config.trial_suite(params, workers)
    result = run_suite(
        suite, run_dir, workers=workers, progress=False, report=True, backend=backend, on_episode=on_episode
    )
    frame = read_episodes_csv(run_dir / "episodes.csv")
    rows = frame.to_dict(orient="records")
    del result
    try:
        return params, score_trial(rows, config.objective, config.stop_penalty, config.tank_penalty)
    except ValueError as exc:
        return params, str(exc)


def _finish_trial(study: Any, trial: Any, params: dict[str, Any], outcome: TrialScore | str, out: Path) -> None:
    trial.set_user_attr("run_dir", str((out / "trials" / params_digest(params)).relative_to(out)))
    if isinstance(outcome, str):
        trial.set_user_attr("error", outcome)
        study.tell(trial, state=_states().FAIL)
        return
    for key, value in outcome.attrs().items():
        trial.set_user_attr(key, value)
    study.tell(trial, outcome.value)


def run_tune(
    config: TuneConfig,
    out: str | Path,
    *,
    trials: int,
    workers: int = 1,
    backend: Any = None,
    progress: bool = True,
    heldout: bool = True,
    log: Callable[[str], None] | None = None,
) -> TuneResult:
    """Run (or resume, or extend) the tune of ``config`` in ``out`` until ``trials`` trials have finished.

    Args:
        config: the tune.
        out: the study folder (created if needed).
        trials: total trials to have finished (complete or failed), counting earlier runs.
        workers: worker processes per trial suite (episodes of one trial run in parallel).
        backend: a :mod:`~vicbench.benchmark.backends` backend for the episodes (default local).
        progress: the progress bar (trials, with the best value so far) on stderr.
        heldout: end with the held-out comparison (:func:`vicbench.tuning.heldout.compare`).
        log: where notes go (default: nowhere).

    Raises:
        ConfigError: bad ``trials``/``workers``, ``out`` a file, a stranger's folder, a study of another
            configuration, or in use by another tune.
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ConfigError(f"--trials: expected an integer >= 1, got {trials!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"--workers: expected an integer >= 1, got {workers!r}")
    out = Path(out)
    space = config.space
    note = log or (lambda _msg: None)
    with _claim(out, config):
        study = _load_study(out, config)
        ts = _states()
        if not study.get_trials(deepcopy=False):
            defaults = space.defaults()
            if defaults is not None:
                study.enqueue_trial(defaults, user_attrs={"baseline": True})
        ran = 0
        from tqdm.auto import tqdm

        bar = tqdm(
            total=trials,
            initial=min(len(_finished(study)), trials),
            desc="trials",
            unit="trial",
            dynamic_ncols=True,
            disable=not progress,
        )
        try:
            episodes = {"n": 0}

            def on_episode(_row: dict[str, Any]) -> None:
                episodes["n"] += 1
                bar.set_postfix_str(_postfix(study, f"episode {episodes['n']}/{config.seeds}"), refresh=True)

            optuna = _optuna()
            stale = [t for t in study.get_trials(deepcopy=False) if t.state == ts.RUNNING]
            for frozen in stale:  # a tune killed mid-trial: finish that trial with the parameters it drew
                trial = optuna.trial.Trial(study, frozen._trial_id)
                if set(frozen.params) != set(space.tuned):
                    trial.set_user_attr("error", "interrupted before its parameters were drawn")
                    study.tell(trial, state=ts.FAIL)
                    continue
                note(f"resuming trial {frozen.number} (interrupted)")
                episodes["n"] = 0
                params, outcome = _evaluate(config, space, dict(frozen.params), out, workers, backend, on_episode)
                _finish_trial(study, trial, params, outcome, out)
                ran += 1
                write_outputs(study, out, config, space)
                bar.update(1)
            while len(_finished(study)) < trials:
                trial = study.ask()
                values = {p.name: trial.suggest_float(p.name, p.low, p.high, log=p.log) for p in space.parameters}
                episodes["n"] = 0
                bar.set_postfix_str(_postfix(study, f"trial {trial.number}"), refresh=True)
                params, outcome = _evaluate(config, space, values, out, workers, backend, on_episode)
                _finish_trial(study, trial, params, outcome, out)
                ran += 1
                write_outputs(study, out, config, space)
                bar.update(1)
                bar.set_postfix_str(_postfix(study, ""), refresh=True)
        finally:
            bar.close()
        write_outputs(study, out, config, space)
        result = _result(study, out, config, space, ran)
        if heldout and config.held_out > 0 and result.best_trial >= 0:
            from vicbench.tuning.heldout import compare

            result.heldout = compare(config, result.best_params, out, workers=workers, backend=backend, log=note)
        return result


def _postfix(study: Any, extra: str) -> str:
    ts = _states()
    done = [t for t in study.get_trials(deepcopy=False) if t.state == ts.COMPLETE]
    best = f"best {min(t.value for t in done):.4g} (#{min(done, key=lambda t: t.value).number})" if done else "best -"
    return f"{best}{', ' + extra if extra else ''}"


def _result(study: Any, out: Path, config: TuneConfig, space: SearchSpace, ran: int) -> TuneResult:
    ts = _states()
    trials = study.get_trials(deepcopy=False)
    done = [t for t in trials if t.state == ts.COMPLETE]
    failed = sum(t.state == ts.FAIL for t in trials)
    base = [t for t in done if t.user_attrs.get("baseline")]
    baseline = base[0].value if base else math.nan
    if not done:
        return TuneResult(out, len(_finished(study)), ran, failed, math.nan, {}, -1, baseline)
    best = min(done, key=lambda t: (t.value, t.number))
    params = compose_params(space, dict(best.params), config.policy_params)
    return TuneResult(out, len(_finished(study)), ran, failed, float(best.value), params, best.number, baseline)


def write_outputs(study: Any, out: Path, config: TuneConfig, space: SearchSpace) -> None:
    """Rewrite ``trials.csv``, ``best_params.yaml`` and ``history.png`` from the study (each atomically)."""
    ts = _states()
    trials = sorted(study.get_trials(deepcopy=False), key=lambda t: t.number)
    comp = ("force_rmse_z", "force_mae_z", "safety_stops", "tank_below_eps_s", "episodes")
    header = ["number", "state", "value", "baseline", *comp, *space.tuned, "run_dir", "error"]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for t in trials:
        value = "" if t.value is None else repr(float(t.value))
        ua = t.user_attrs
        writer.writerow(
            [t.number, t.state.name, value, bool(ua.get("baseline", False)), *(ua.get(k, "") for k in comp)]
            + [t.params.get(n, "") for n in space.tuned]
            + [ua.get("run_dir", ""), ua.get("error", "")]
        )
    atomic_write_text(out / "trials.csv", buf.getvalue())
    done = [t for t in trials if t.state == ts.COMPLETE]
    if not done:
        return
    best = min(done, key=lambda t: (t.value, t.number))
    params = compose_params(space, dict(best.params), config.policy_params)
    _write_best(out, config, best, params, len(done))
    _write_history(out, config, done)


def _write_best(out: Path, config: TuneConfig, best: Any, params: dict[str, Any], n_done: int) -> None:
    import yaml

    head = (
        f"# vicbench tune: the best of {n_done} completed trial(s), trial {best.number}, "
        f"{config.objective} = {best.value:.6g} on training seeds of {config.condition!r}.\n"
        f"# Use unchanged as a suite's policy parameters: policies: [{{name: {config.policy}, params: <this>}}]\n"
    )
    body = yaml.safe_dump(to_jsonable(params), sort_keys=True, default_flow_style=None)
    atomic_write_text(best_params_path(out), head + body)


def _write_history(out: Path, config: TuneConfig, done: list[Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xs = [t.number for t in done]
    ys = [float(t.value) for t in done]
    best: list[float] = []
    for y in ys:
        best.append(y if not best else min(best[-1], y))
    fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=110)
    ax.plot(xs, ys, "o", color="tab:blue", label="trial")
    ax.step(xs, best, where="post", color="tab:red", label="best so far")
    base = [t for t in done if t.user_attrs.get("baseline")]
    if base:
        ax.axhline(float(base[0].value), color="grey", ls="--", lw=1, label=f"{config.policy}'s own parameters")
    ax.set_xlabel("trial")
    ax.set_ylabel(config.objective)
    ax.set_title(f"vicbench tune {config.policy} on {config.condition} ({config.seeds} training seeds)")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    atomic_write_bytes(out / "history.png", buf.getvalue())
