"""The command line's progress bar of a batch (tqdm, optional)."""

from __future__ import annotations

from typing import Any

from lineart.batch.report import JobResult


class ProgressBar:
    """For the command line: a tqdm bar on stderr (drawings done of total, rate, ETA, failed and
    skipped counts), used as ``on_result``. Shows nothing if tqdm is not installed, if
    ``enabled`` is false or if stderr is not a terminal."""

    def __init__(self, total: int, *, enabled: bool = True) -> None:
        self.failed = 0
        self.skipped = 0
        self._bar: Any = None
        if not enabled:
            return
        try:
            from tqdm import tqdm
        except ImportError:
            return
        import sys

        self._bar = tqdm(total=total, unit="drawing", file=sys.stderr, disable=None, dynamic_ncols=True, smoothing=0.1)

    def __call__(self, result: JobResult) -> None:
        self.failed += result.status == "failed"
        self.skipped += result.status == "skipped"
        if self._bar is not None:
            self._bar.set_postfix(failed=self.failed, skipped=self.skipped, refresh=False)
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
