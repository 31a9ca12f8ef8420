"""One episode to run: policy x condition x seed, with everything needed to run it anywhere."""

from __future__ import annotations

import copy
import functools
import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

from vicbench import __version__
from vicbench.benchmark.dependencies import dependency_digests
from vicbench.benchmark.suite import PolicySpec, SuiteConfig, check_label
from vicbench.errors import ConfigError, DataFormatError

__all__ = ["EpisodeTask", "suite_tasks"]


@dataclass(frozen=True)
class EpisodeTask:
    """A fully specified episode (picklable, so it can be sent to a worker process).

    Attributes:
        policy: the policy spec.
        condition: condition name.
        env_id: Gymnasium id of the condition's environment.
        env_kwargs: ``gym.make`` keyword arguments.
        seed: episode seed.
        max_decisions: safety cap on the number of decisions, or ``None``.
    """

    policy: PolicySpec
    condition: str
    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    max_decisions: int | None = None

    @property
    def key(self) -> str:
        """``<policy label>__<condition>__<seed>``: file stem of the episode's results."""
        return f"{self.policy.label}__{self.condition}__{self.seed}"

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (inverse of :meth:`from_dict`)."""
        return {
            "policy": self.policy.to_dict(),
            "condition": self.condition,
            "env_id": self.env_id,
            "env_kwargs": copy.deepcopy(self.env_kwargs),
            "seed": self.seed,
            "max_decisions": self.max_decisions,
        }

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> EpisodeTask:
        """From :meth:`to_dict` output; a malformed mapping raises :class:`DataFormatError`."""
        try:
            seed = values["seed"]
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
            max_decisions = values.get("max_decisions")
            if max_decisions is not None and (isinstance(max_decisions, bool) or not isinstance(max_decisions, int)):
                raise ValueError(f"max_decisions must be an integer or null, got {max_decisions!r}")
            return cls(
                policy=PolicySpec.from_value(values["policy"]),
                condition=check_label("condition", values["condition"]),
                env_id=str(values["env_id"]),
                env_kwargs=dict(values.get("env_kwargs") or {}),
                seed=seed,
                max_decisions=max_decisions,
            )
        except (KeyError, TypeError, ValueError, ConfigError) as exc:
            raise DataFormatError(f"episode task: malformed ({type(exc).__name__}: {exc})") from exc

    @functools.cached_property
    def dependencies(self) -> dict[str, str]:
        """SHA-256 of every file the episode's settings name (see :func:`dependency_digests`)."""
        return dependency_digests(self.env_kwargs, self.policy.params, policy_name=self.policy.name)

    def fingerprint(self) -> str:
        """SHA-256 of everything that determines the episode's outcome (resume skips only exact matches).

        Covers the settings, the content of every file they name (params, reference, disturbance
        YAML, a policy's file), the policy's name and parameters, and the vicbench version.
        """
        d = self.to_dict()
        payload = {k: d[k] for k in ("condition", "env_id", "env_kwargs", "seed", "max_decisions")}
        payload["policy"] = {"name": self.policy.name, "params": self.policy.params}
        payload["files"] = self.dependencies
        payload["vicbench"] = __version__
        blob = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(blob.encode()).hexdigest()


def suite_tasks(suite: SuiteConfig) -> list[EpisodeTask]:
    """Every episode of ``suite``, ordered policy, condition, seed (the order of the tables).

    Counted first: more than ``suite.max_episodes`` is a :class:`ConfigError` before any task is built.
    """
    suite.check_episode_count()
    return [
        EpisodeTask(
            policy=p,
            condition=c,
            env_id=suite.env_id(c),
            env_kwargs=suite.kwargs_for(c),
            seed=s,
            max_decisions=suite.max_decisions,
        )
        for p in suite.policies
        for c in suite.conditions
        for s in suite.seeds
    ]
