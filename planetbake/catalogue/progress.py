"""The catalogue's progress bar (tqdm): jobs done of total, running, failed, ETA."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any

from .jobs import JobResult

if TYPE_CHECKING:
    from tqdm import tqdm


class ProgressBar:
    """A ``progress`` callback for ``run_catalogue`` drawing one bar on stderr; the
    ETA counts only jobs run in this session (skipped ones are done at the start)."""

    def __init__(self) -> None:
        self.bar: tqdm[Any] | None = None

    def __call__(self, event: str, result: JobResult | None, state: dict) -> None:
        from tqdm import tqdm

        if self.bar is None:
            tqdm.monitor_interval = 0  # no monitor thread beside the pool
            self.bar = tqdm(
                total=state["total"],
                initial=state["done"],
                unit="job",
                file=sys.stderr,
                dynamic_ncols=True,
                smoothing=0.1,
                disable=None,
            )  # no bar when stderr is not a terminal
        if event == "done":
            self.bar.update(1)
            if result is not None and result.status == "failed":
                self.bar.write(f"failed: {result.job.folder}: {result.message}", file=sys.stderr)
        self.bar.set_postfix_str(
            f"running {state['running']}, failed {state['failed']}, skipped {state['skipped']}",
            refresh=True,
        )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
