"""Runs the protocol: every (method, case, task, trial) episode, in parallel
over local processes (the default) or on a Dask cluster (`cluster.py`), each
episode seeded by its own indices so the result does not depend on the
order, the number of workers or the engine.

A long run keeps a checkpoint (one JSON line per finished episode): run again
with the same checkpoint and only the missing episodes run, so an interrupted
run loses at most the episodes in flight. Jobs go trial by trial, so an
interrupted run leaves whole trials behind it.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

from hjb_drake.benchmark.episodes import EpisodeSummary, Method, Protocol
from hjb_drake.benchmark.jobs import Job, JobContext, run_job
from hjb_drake.benchmark.tasks import CASES, TaskSet
from hjb_drake.loading import check_count
from hjb_drake.progress import Progress

if TYPE_CHECKING:
    from hjb_drake.benchmark.cluster import Cluster


# The process pool's worker state: the run's context, set once per process
# by the pool's initializer.
_WORKER: dict = {}


def _init_worker(context: JobContext) -> None:
    _WORKER["context"] = context


def _run_job(job: Job) -> dict:
    return run_job(_WORKER["context"], job)


def make_jobs(
    methods: list[Method],
    task_set: TaskSet,
    protocol: Protocol,
    cases: Iterable[str] = CASES,
    max_tasks: int | None = None,
) -> list[Job]:
    jobs = []
    cases = list(cases)
    for trial in range(protocol.num_trials):
        for m in range(len(methods)):
            for case in cases:
                count = len(task_set.case(case))
                if max_tasks is not None:
                    count = min(count, max_tasks)
                for task_index in range(count):
                    jobs.append(Job(m, case, task_index, trial))
    return jobs


def episode_key(method: str, case: str, task_id: str, trial: int) -> str:
    """The identity of an episode across runs (what a checkpoint stores)."""
    return f"{method}/{case}/{task_id}/{trial}"


def job_key(methods: list[Method], task_set: TaskSet, job: Job) -> str:
    """The episode key of a job (see ``episode_key``)."""
    task = task_set.case(job.case)[job.task_index]
    return episode_key(
        methods[job.method_index].name, job.case, task.task_id, job.trial
    )


def load_checkpoint(path: Path | None) -> dict[str, dict]:
    """Returns the finished episodes of a checkpoint file by job key (an
    unfinished last line, from a run killed while writing, is ignored)."""
    if path is None or not Path(path).exists():
        return {}
    done = {}
    for line in Path(path).read_text().splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        done[record["key"]] = record["summary"]
    return done


def forget_methods(checkpoint: Path, methods: Iterable[str]) -> None:
    """Rewrites `checkpoint` without the episodes of `methods` (by name),
    so that a resumed run runs them again (and without an unfinished last
    line, which a run appending to it would otherwise join)."""
    path = Path(checkpoint)
    if not path.exists():
        return
    names = set(methods)
    kept = {
        key: summary
        for key, summary in load_checkpoint(path).items()
        if summary["method"] not in names
    }
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(
        "".join(_checkpoint_line(key, summary) for key, summary in kept.items())
    )
    temporary.replace(path)


def _checkpoint_line(key: str, summary: dict) -> str:
    """One checkpoint record, as ``load_checkpoint`` reads it back."""
    return json.dumps({"key": key, "summary": summary}) + "\n"


def comma_separated(text: str) -> list[str]:
    """The stripped, non-empty items of a comma-separated flag value."""
    return [item.strip() for item in text.split(",") if item.strip()]


def names_error(flag: str, names: list[str], known: Iterable[str]):
    """What is wrong with a comma-separated `flag` naming `names` of
    `known` (one line for the command line), or None."""
    known = list(known)
    if not names:
        return f"{flag}: none given (of: {', '.join(known)})"
    unknown = [name for name in names if name not in known]
    if unknown:
        return f"{flag}: unknown {', '.join(unknown)} (known: {', '.join(known)})"
    return None


def rerun_error(rerun: Iterable[str], methods: Iterable[str], resume: bool):
    """What is wrong with a ``--rerun`` of the method names `rerun` in a run
    of `methods` (one line for the command line), or None."""
    rerun = set(rerun)
    if rerun and not resume:
        return "--rerun needs --resume (it reruns part of a run)"
    unknown = rerun - set(methods)
    if unknown:
        return f"--rerun: {', '.join(sorted(unknown))} not among --methods"
    return None


def finished_episodes(
    checkpoint: Path | None, previous: Iterable[EpisodeSummary] = ()
) -> dict[str, dict]:
    """The episodes already run, by key: an earlier run's summaries and a
    checkpoint's records (the checkpoint wins where both have one)."""
    done = {
        episode_key(s.method, s.case, s.task_id, s.trial): asdict(s) for s in previous
    }
    done.update(load_checkpoint(checkpoint))
    return done


def run_jobs(
    methods: list[Method],
    task_set: TaskSet,
    protocol: Protocol,
    jobs: list[Job],
    *,
    workers: int | None = None,
    progress: bool = True,
    checkpoint: Path | None = None,
    previous: Iterable[EpisodeSummary] = (),
    cluster: Cluster | None = None,
    episodes_per_process: int | None = None,
) -> list[EpisodeSummary]:
    """Runs the jobs over `workers` processes (the machine's cores by
    default), or on `cluster`'s workers when given (`workers` is then
    ignored), with a progress bar; returns the summaries in job order.

    A worker process runs as many episodes as it is given: one frees each
    episode's diagram, so its memory stays flat (docs/results/memory.md).
    With `episodes_per_process`, worker processes are replaced by fresh ones
    after that many episodes each, which bounds what a process can keep of
    episodes whose systems do not free their diagram (a system class of a
    user's without ``__slots__`` on drake 1.51 / Python 3.11, see
    ``hjb_drake.systems.callbacks``): locally the jobs go to one pool
    after another, each of `workers` processes for at most `workers` x
    `episodes_per_process` jobs (with one worker, the jobs run in this
    process when they are no more than `episodes_per_process`); on a
    cluster they go in batches of `episodes_per_process` a worker, and the
    cluster's workers are restarted between two batches
    (``Cluster.restart_workers``: they need nannies, Dask's default). An
    episode's result does not depend on which process runs it.

    With a `checkpoint` file, jobs it already holds are not run again and
    every finished job is appended to it as it arrives (in the order they
    finish). Episodes in `previous` (an earlier run's summaries) count as
    done too."""
    workers = workers or os.cpu_count() or 1
    if episodes_per_process is not None:
        check_count(episodes_per_process, "episodes_per_process", minimum=1)
    context = JobContext(methods, task_set, protocol)
    done = finished_episodes(checkpoint, previous)
    results: list[dict | None] = [
        done.get(job_key(methods, task_set, job)) for job in jobs
    ]
    pending = [i for i, result in enumerate(results) if result is None]
    with contextlib.ExitStack() as stack:
        sink = None
        if checkpoint is not None:
            Path(checkpoint).parent.mkdir(parents=True, exist_ok=True)
            sink = stack.enter_context(open(checkpoint, "a"))
        bar = None
        if progress:
            # (A bar on a terminal, a periodic line in a log.)
            bar = stack.enter_context(
                Progress(len(jobs), initial=len(jobs) - len(pending))
            )

        def finish(i: int, result: dict) -> None:
            results[i] = result
            if sink is not None:
                sink.write(
                    _checkpoint_line(job_key(methods, task_set, jobs[i]), result)
                )
                sink.flush()
            if bar:
                bar.update()

        if cluster is not None:
            todo = [jobs[i] for i in pending]
            for k, result in cluster.run(
                context, todo, episodes_per_worker=episodes_per_process
            ):
                finish(pending[k], result)
        elif workers == 1 and (
            episodes_per_process is None or len(pending) <= episodes_per_process
        ):
            for i in pending:
                finish(i, run_job(context, jobs[i]))
        elif pending:
            per_pool = len(pending)
            if episodes_per_process is not None:
                per_pool = workers * episodes_per_process
            for first in range(0, len(pending), per_pool):
                batch = pending[first : first + per_pool]
                with ProcessPoolExecutor(
                    max_workers=workers,
                    initializer=_init_worker,
                    initargs=(context,),
                ) as pool:
                    chunk = max(1, min(16, len(batch) // (8 * workers) or 1))
                    todo = [jobs[i] for i in batch]
                    for i, result in zip(
                        batch, pool.map(_run_job, todo, chunksize=chunk)
                    ):
                        finish(i, result)
    return [EpisodeSummary(**r) for r in results]
