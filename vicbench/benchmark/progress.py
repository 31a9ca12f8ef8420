"""A run's progress display: episodes done / running / failed, with rate and ETA (tqdm, on stderr)."""

from __future__ import annotations

from types import TracebackType

from tqdm.auto import tqdm

__all__ = ["EpisodeProgress"]


class EpisodeProgress:
    """A progress bar over the episodes of a run; a silent no-op when ``enabled`` is false.

    Args:
        total: episodes in the suite.
        skipped: episodes already finished (resume); counted as done, not in the rate.
        enabled: show the bar.
    """

    def __init__(self, total: int, skipped: int = 0, *, enabled: bool = True) -> None:
        self._bar = (
            tqdm(total=total, initial=skipped, desc="episodes", unit="ep", dynamic_ncols=True, leave=True)
            if enabled
            else None
        )
        self.failed = 0
        self.running = 0
        self.skipped = skipped
        self._refresh()

    def _refresh(self) -> None:
        if self._bar is not None:
            self._bar.set_postfix(running=self.running, failed=self.failed, skipped=self.skipped, refresh=True)

    def set_running(self, running: int) -> None:
        """Number of episodes currently executing."""
        if running != self.running:
            self.running = running
            self._refresh()

    def episode_done(self, ok: bool) -> None:
        """One more episode finished (``ok`` false counts it as failed); it no longer counts as running."""
        if not ok:
            self.failed += 1
        self.running = max(0, self.running - 1)
        if self._bar is not None:
            self._bar.update(1)
        self._refresh()

    def close(self) -> None:
        """Close the bar (nothing runs any more: the last state it shows says so)."""
        if self.running:
            self.running = 0
            self._refresh()
        if self._bar is not None:
            self._bar.close()

    def __enter__(self) -> EpisodeProgress:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
