"""Executors: where a catalogue's jobs run. One registry entry per executor.

Each executor is ``run(jobs, options, on_start) -> iterator of JobResult`` (in
completion order), calls ``on_start(job)`` when it hands a job to a worker, and
turns any failure of a job into a 'failed' result rather than raising. Every
executor runs the same ``jobs.run_job``/``jobs.bake_to_bytes`` on the same
validated preset, so a job's files are byte-identical whichever ran it.

- ``serial``: one job after the other in this process.
- ``local``: a process pool; at most ``workers`` jobs, and never more than the
  memory limit holds (the sum of ``resources.estimate_peak_bytes`` of the jobs
  running stays below it; a job that alone exceeds it fails without running).
- ``dask``: a Dask distributed cluster at ``options.scheduler``; workers need
  the same planetbake, not a shared file system (files come back as bytes and
  are committed here); a job whose worker dies is submitted again, up to
  ``options.retries`` times.
"""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from ..errors import InputError
from ..resources import available_bytes, estimate_peak_bytes, format_bytes
from .expand import Job, code_hash
from .jobs import JobResult, bake_to_bytes, prepare_folder, run_job


@dataclass(frozen=True)
class RunOptions:
    """root: the catalogue's output folder; workers: most jobs at once (default the
    CPU count); memory_limit: bytes the local pool may fill (default the machine's
    available memory); scheduler: a Dask address such as tcp://10.0.0.5:8786;
    retries: new attempts for a job whose Dask worker was lost."""

    root: Path
    workers: int | None = None
    memory_limit: int | None = None
    scheduler: str | None = None
    retries: int = 2


OnStart = Callable[[Job], None]
Executor = Callable[[list[Job], RunOptions, OnStart], Iterator[JobResult]]
EXECUTORS: dict[str, Executor] = {}


def register(name: str) -> Callable[[Executor], Executor]:
    def add(fn: Executor) -> Executor:
        EXECUTORS[name] = fn
        return fn

    return add


@register("serial")
def run_serial(jobs: list[Job], options: RunOptions, on_start: OnStart) -> Iterator[JobResult]:
    code = code_hash()
    for job in jobs:
        on_start(job)
        yield run_job(job, str(options.root), code)


def memory_plan(jobs: list[Job]) -> dict[str, int]:
    """Estimated peak bytes of each job, by key (the local pool's admission figures)."""
    return {job.key: estimate_peak_bytes(job.to_preset()) for job in jobs}


@register("local")
def run_local(jobs: list[Job], options: RunOptions, on_start: OnStart) -> Iterator[JobResult]:
    limit = options.memory_limit or available_bytes()
    need = memory_plan(jobs)
    workers = max(1, min(options.workers or os.cpu_count() or 1, len(jobs)))
    code = code_hash()
    queue = deque(jobs)
    # forkserver: workers start from a clean process that has imported the baking
    # code once (no threads of this process inherited, no import per job).
    ctx = get_context("forkserver")
    ctx.set_forkserver_preload(["planetbake.pipeline", "planetbake.output"])
    while queue:
        pool = ProcessPoolExecutor(workers, mp_context=ctx)
        running: dict = {}
        used, broken = 0, False
        try:
            while queue or running:
                while queue and not broken and len(running) < workers:
                    job = queue[0]
                    if need[job.key] > limit:
                        queue.popleft()
                        yield JobResult(
                            job,
                            "failed",
                            message=(
                                f"needs about {format_bytes(need[job.key])} of memory; the limit "
                                f"is {format_bytes(limit)}"
                            ),
                        )
                        continue
                    if running and used + need[job.key] > limit:
                        break  # wait until enough memory is free
                    queue.popleft()
                    running[pool.submit(run_job, job, str(options.root), code)] = job
                    used += need[job.key]
                    on_start(job)
                if not running:
                    break
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in done:
                    job = running.pop(future)
                    used -= need[job.key]
                    try:
                        yield future.result()
                    except BrokenProcessPool:
                        broken = True  # a worker died (killed, out of memory): start anew
                        yield JobResult(
                            job,
                            "failed",
                            message=("its worker process died (killed, or out of memory)"),
                        )
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _lost_worker_errors() -> tuple[type[BaseException], ...]:
    from distributed.comm.core import CommClosedError
    from distributed.scheduler import KilledWorker

    return (KilledWorker, CommClosedError)


@register("dask")
def run_dask(jobs: list[Job], options: RunOptions, on_start: OnStart) -> Iterator[JobResult]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError(
            "--scheduler needs Dask distributed: pip install 'planetbake[dask]'"
        ) from None
    address = options.scheduler
    if address == "auto":  # Dask's own configuration: DASK_SCHEDULER_ADDRESS or ~/.config/dask
        import dask

        address = dask.config.get("scheduler-address", None)
        if not address:
            raise InputError("--scheduler auto: Dask's configuration names no scheduler-address")
    try:
        client = Client(address, timeout="20s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"--scheduler {address}: cannot connect: {exc}") from None
    lost = _lost_worker_errors()
    code = code_hash()
    try:
        futures: dict = {}

        def submit(job: Job, attempt: int):
            f = client.submit(
                bake_to_bytes,
                job,
                code,
                key=f"planetbake-{job.key}-{attempt}",
                pure=False,
                retries=0,
            )
            futures[f] = (job, attempt)
            return f

        pending = as_completed([submit(job, 0) for job in jobs], loop=client.loop)
        # The scheduler does not tell when a task starts: count as running as many
        # jobs as the cluster has threads, one more as each ends.
        slots = max(1, sum(client.nthreads().values()))
        started = min(slots, len(jobs))
        for job in jobs[:started]:
            on_start(job)
        for future in pending:
            job, attempt = futures.pop(future)
            error = future.exception() if future.status == "error" else None
            if isinstance(error, lost) and attempt < options.retries:
                pending.add(submit(job, attempt + 1))  # the worker died: bake it elsewhere
                continue
            yield _dask_result(future, error, job, attempt, options.root)
            if started < len(jobs):
                on_start(jobs[started])
                started += 1
    finally:
        client.close()


def _dask_result(future, exc, job: Job, attempt: int, root: Path) -> JobResult:
    """The JobResult of a finished Dask future; an ok bake's files committed under ``root``."""
    from ..output import commit_folder

    if exc is not None:
        return JobResult(
            job, "failed", message=f"{type(exc).__name__}: {exc}", attempts=attempt + 1
        )
    result, data = future.result()
    future.release()
    result.attempts = attempt + 1
    if result.status == "ok":
        try:
            folder = prepare_folder(root, job)
            commit_folder(data, folder / job.name)
        except Exception as exc:
            return JobResult(
                job,
                "failed",
                message=f"writing failed: {exc}",
                worker=result.worker,
                attempts=attempt + 1,
            )
    return result
