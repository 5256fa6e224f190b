"""The benchmark's episodes on a Dask distributed cluster: an existing one
(``--cluster tcp://host:8786``, a scheduler's address) or one started here
(``--cluster local``, a `LocalCluster` of ``--workers`` processes).

Dask is an optional extra (``pip install "hjb-drake[cluster]"``) imported only
when a cluster is asked for. The workers must run the same hjb-drake, drake
and numpy as this process (checked on connecting), and should have one
thread each: an episode is Python-bound, so threads of one worker do not run
episodes in parallel.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import platform
import sys
from collections.abc import Callable, Iterator
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING

import numpy as np

from hjb_drake.versions import drake_version

if TYPE_CHECKING:
    from distributed import Client

    from hjb_drake.benchmark.jobs import Job, JobContext

# What ``--cluster`` takes to start a cluster on this machine.
LOCAL = "local"
# Seconds to wait for a scheduler to answer, and then for a first worker.
CONNECT_TIMEOUT = 10.0
# Seconds to wait for the workers to come back from a restart (each imports
# pydrake again).
RESTART_TIMEOUT = 120.0
INSTALL_HINT = (
    'pip install "hjb-drake[cluster]" (from a checkout: pip install -e ".[cluster]")'
)


class ClusterError(RuntimeError):
    """A cluster that cannot be used, said in one line."""


def add_cluster_argument(parser: argparse.ArgumentParser) -> None:
    """Adds ``--cluster ADDRESS|local`` (the drivers' shared flag)."""
    parser.add_argument(
        "--cluster",
        metavar="ADDRESS|local",
        help="run the episodes on a Dask cluster: a scheduler's address "
        "(tcp://host:8786), or `local` to start one here with --workers "
        "processes; --workers is ignored with an address (default: a local "
        "process pool, no Dask). Needs the `cluster` extra",
    )


def run_with_cluster(
    args: argparse.Namespace, body: Callable[[Cluster | None], int]
) -> int:
    """Returns ``body(cluster)``, called inside the cluster ``args.cluster``
    names (None without ``--cluster``: the process pool); a cluster that
    cannot be used (not installed, not reachable, mismatched) prints one
    line on stderr and returns 2."""
    if args.cluster is None:
        return body(None)
    workers = getattr(args, "workers", None) or os.cpu_count() or 1
    try:
        with open_cluster(
            args.cluster, workers=workers, connect_timeout=CONNECT_TIMEOUT
        ) as cluster:
            print(f"cluster: {cluster.describe()}", flush=True)
            return body(cluster)
    except ClusterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def worker_software() -> tuple[str, str, str, str]:
    """What must match between this process and the workers for their
    episodes to be this process's: (Python major.minor, hjb-drake, drake,
    numpy)."""
    try:
        package = version("hjb-drake")
    except PackageNotFoundError:
        package = "unknown"
    python = ".".join(platform.python_version_tuple()[:2])
    return (python, package, drake_version(), np.__version__)


def _describe_software(software: tuple[str, str, str, str]) -> str:
    python, package, drake, numpy = software
    return f"Python {python}, hjb-drake {package}, drake {drake}, numpy {numpy}"


@contextlib.contextmanager
def _quiet_logs() -> Iterator[None]:
    # Dask logs each failed connection attempt and each worker's shutdown;
    # the one line of a ClusterError says what matters.
    logger = logging.getLogger("distributed")
    before = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        logger.setLevel(before)


@contextlib.contextmanager
def open_cluster(
    address: str, *, workers: int = 2, connect_timeout: float = CONNECT_TIMEOUT
) -> Iterator[Cluster]:
    """Connects to the Dask scheduler at `address`, or with ``"local"``
    starts a local cluster of `workers` processes of one thread each (closed
    on leaving); yields the `Cluster`. Raises ClusterError when Dask is not
    installed, the scheduler does not answer within `connect_timeout`
    seconds or has no worker by then, or the workers run other software."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ClusterError(
            f"--cluster needs Dask distributed, which is not installed: {INSTALL_HINT}"
        ) from None
    with contextlib.ExitStack() as stack:
        # (Callbacks run last-in first-out: the level comes back after the
        # client and the local cluster have closed, quietly.)
        logger = logging.getLogger("distributed")
        stack.callback(logger.setLevel, logger.level)
        if address == LOCAL:
            try:
                with _quiet_logs():
                    local = LocalCluster(
                        n_workers=workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        silence_logs=logging.ERROR,
                    )
            except (RuntimeError, OSError, TimeoutError) as exc:
                raise ClusterError(
                    f"--cluster local: could not start {workers} Dask workers "
                    f"({type(exc).__name__}: {exc})"
                ) from None
            stack.enter_context(local)
            client = stack.enter_context(Client(local))
            name = "a local Dask cluster"
        else:
            try:
                with _quiet_logs():
                    client = Client(address, timeout=connect_timeout)
            except (OSError, TimeoutError, ValueError, TypeError) as exc:
                raise ClusterError(
                    f"--cluster {address}: no Dask scheduler answered "
                    f"({type(exc).__name__}: {exc})"
                ) from None
            stack.enter_context(client)
            try:
                client.wait_for_workers(1, timeout=connect_timeout)
            except TimeoutError:
                raise ClusterError(
                    f"--cluster {address}: the scheduler has no worker after "
                    f"{connect_timeout:g} s (start some: dask worker {address} "
                    "--nthreads 1)"
                ) from None
            name = f"the Dask scheduler at {address}"
        _check_workers(client, address)
        stack.callback(logger.setLevel, logging.CRITICAL)
        yield Cluster(client, name)


def _check_workers(client: Client, address: str) -> None:
    """Raises ClusterError unless every worker runs this process's software."""
    here = worker_software()
    try:
        theirs = client.run(worker_software)
    # (A worker that cannot unpickle the function, e.g. one whose hjb_drake
    # lacks this module, comes back as a bare Exception naming the error.)
    except Exception as exc:  # noqa: BLE001
        raise ClusterError(
            f"--cluster {address}: the workers cannot run hjb-drake "
            f"({type(exc).__name__}: {exc}); install the same hjb-drake there"
        ) from None
    for worker, software in theirs.items():
        if tuple(software) != here:
            raise ClusterError(
                f"--cluster {address}: worker {worker} runs "
                f"{_describe_software(tuple(software))}, this process "
                f"{_describe_software(here)}: their episodes would differ"
            )


class Cluster:
    """A connected Dask client: where `run_jobs` sends its jobs when given
    one."""

    def __init__(self, client: Client, name: str):
        self._client = client
        self._name = name
        # How many times `restart_workers` replaced the workers.
        self.restarts = 0

    def worker_threads(self) -> list[int]:
        """The thread count of each worker connected now."""
        return list(self._client.nthreads().values())

    def describe(self) -> str:
        """``the Dask scheduler at tcp://host:8786: 8 workers, 8 threads``
        (what the results pages say the episodes ran on)."""
        threads = self.worker_threads()
        return f"{self._name}: {len(threads)} workers, {sum(threads)} threads"

    def restart_workers(self) -> None:
        """Replaces every worker process by a fresh one (their nannies
        restart them; Dask's ``Client.restart_workers``). Raises
        ClusterError when a worker cannot be restarted (one started without
        a nanny, ``dask worker --no-nanny``)."""
        workers = list(self._client.scheduler_info()["workers"])
        try:
            status = self._client.restart_workers(workers, timeout=RESTART_TIMEOUT)
        except Exception as exc:  # noqa: BLE001 (Dask raises several kinds)
            raise ClusterError(
                f"{self._name}: could not restart the workers "
                f"({type(exc).__name__}: {exc}); start them with a nanny (the "
                "default of `dask worker`); the finished episodes are kept in "
                "the checkpoint"
            ) from None
        failed = sorted(w for w, result in status.items() if result != "OK")
        if failed:
            raise ClusterError(
                f"{self._name}: workers {', '.join(failed)} did not restart; "
                "the finished episodes are kept in the checkpoint"
            )
        self.restarts += 1

    def run(
        self,
        context: JobContext,
        jobs: list[Job],
        *,
        episodes_per_worker: int | None = None,
    ) -> Iterator[tuple[int, dict]]:
        """Runs `jobs` on the workers; yields ``(index in jobs, summary)``
        as each finishes. The context goes to each worker once per call
        (scattered, not sent with every job); jobs are prioritized in their
        order, so the cluster works through them trial by trial. Leaving
        early cancels the jobs not finished.

        With `episodes_per_worker`, the jobs go in batches of that many per
        worker, and every worker process is replaced by a fresh one between
        two batches (`restart_workers`): ``run_jobs(episodes_per_process=...)``
        on a cluster, for episodes whose systems keep their diagram alive."""
        first = 0
        while first < len(jobs):
            count = len(jobs) - first
            if episodes_per_worker is not None:
                if first:
                    self.restart_workers()
                workers = max(1, len(self.worker_threads()))
                count = min(count, episodes_per_worker * workers)
            for k, result in self._run_batch(context, jobs[first : first + count]):
                yield first + k, result
            first += count

    def _run_batch(
        self, context: JobContext, jobs: list[Job]
    ) -> Iterator[tuple[int, dict]]:
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        from hjb_drake.benchmark.jobs import run_job

        client = self._client
        shared = client.scatter(context, broadcast=True, hash=False)
        futures = [
            client.submit(run_job, shared, job, pure=False, priority=len(jobs) - i)
            for i, job in enumerate(jobs)
        ]
        index = {future.key: i for i, future in enumerate(futures)}
        try:
            for future in as_completed(futures):
                try:
                    result = future.result()
                except KilledWorker as exc:
                    raise ClusterError(
                        f"the workers running {jobs[index[future.key]]} died "
                        f"repeatedly ({exc}); the finished episodes are kept "
                        "in the checkpoint"
                    ) from None
                yield index[future.key], result
        finally:
            client.cancel(futures)
            client.cancel([shared])
