"""One job of the protocol (a method, a case, a task, a trial), what every
job of a run reads, and running one: what the process pool and the cluster
engine both execute."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from hjb_drake.benchmark.episodes import Method, Protocol, run_episode
from hjb_drake.benchmark.tasks import TaskSet
from hjb_drake.control.registry import register_controller


@dataclass(frozen=True)
class Job:
    method_index: int
    case: str
    task_index: int
    trial: int


@dataclass(frozen=True)
class JobContext:
    """What every job of a run reads, sent to each worker once: the methods
    (a job names one by index), the task set and the protocol."""

    methods: list[Method]
    task_set: TaskSet
    protocol: Protocol


def run_job(context: JobContext, job: Job) -> dict:
    """Runs one job's episode; returns its summary as a dict (what the
    checkpoint stores)."""
    method = context.methods[job.method_index]
    register_controller(method.spec)
    task = context.task_set.case(job.case)[job.task_index]
    summary = run_episode(
        method, job.case, task, job.task_index, job.trial, context.protocol
    )
    return asdict(summary)
