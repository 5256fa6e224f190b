"""Runs the protocol: every (method, case, task, trial) episode, in parallel
over processes, each episode seeded by its own indices so the result does not
depend on the order or the number of workers."""

from __future__ import annotations

import gc
import os
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass

from hjb_drake.benchmark.episodes import EpisodeSummary, Method, Protocol, run_episode
from hjb_drake.benchmark.tasks import CASES, TaskSet


@dataclass(frozen=True)
class Job:
    method_index: int
    case: str
    task_index: int
    trial: int


_WORKER: dict = {}


def _init_worker(methods: list[Method], task_set: TaskSet, protocol: Protocol) -> None:
    _WORKER.update(methods=methods, task_set=task_set, protocol=protocol)


def _run_job(job: Job) -> dict:
    method = _WORKER["methods"][job.method_index]
    task = _WORKER["task_set"].case(job.case)[job.task_index]
    summary = run_episode(
        method, job.case, task, job.task_index, job.trial, _WORKER["protocol"]
    )
    return asdict(summary)


def make_jobs(
    methods: list[Method],
    task_set: TaskSet,
    protocol: Protocol,
    cases: Iterable[str] = CASES,
    max_tasks: int | None = None,
) -> list[Job]:
    jobs = []
    for m in range(len(methods)):
        for case in cases:
            count = len(task_set.case(case))
            if max_tasks is not None:
                count = min(count, max_tasks)
            for task_index in range(count):
                for trial in range(protocol.num_trials):
                    jobs.append(Job(m, case, task_index, trial))
    return jobs


def run_jobs(
    methods: list[Method],
    task_set: TaskSet,
    protocol: Protocol,
    jobs: list[Job],
    *,
    workers: int | None = None,
    progress: bool = True,
) -> list[EpisodeSummary]:
    """Runs the jobs over `workers` processes (the machine's cores by
    default) with a progress bar; returns the summaries in job order."""
    workers = workers or os.cpu_count() or 1
    results: list[dict | None] = [None] * len(jobs)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="episode", smoothing=0.05)
    if workers == 1:
        _init_worker(methods, task_set, protocol)
        for i, job in enumerate(jobs):
            results[i] = _run_job(job)
            if bar:
                bar.update()
    else:
        with ProcessPoolExecutor(
            max_workers=workers,
            initializer=_init_worker,
            initargs=(methods, task_set, protocol),
        ) as pool:
            chunk = max(1, min(16, len(jobs) // (8 * workers) or 1))
            for i, result in enumerate(pool.map(_run_job, jobs, chunksize=chunk)):
                results[i] = result
                if bar:
                    bar.update()
    if bar:
        bar.close()
    return [EpisodeSummary(**r) for r in results]
