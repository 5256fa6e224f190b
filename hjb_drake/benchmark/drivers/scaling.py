"""How the Table I protocol's wall time grows with workers: the per-episode
cost of its job mix, the 1 -> 2 worker speed-up of the process pool and of a
local Dask cluster, and the expected wall time of the full protocol on 8 and
64 workers from them.

    python benchmarks/scaling.py [--tasks 3] [--output docs/results/scaling.md]

The sample: trial 0 of every method on ``--tasks`` tasks of every case,
spread over the case's tasks, with the gains of
``docs/results/calibration.json`` when it exists. Each episode is timed
alone (one process, one after the other); then the sample runs on 2 workers
of the process pool, and on 1 and 2 workers of a local Dask cluster; the
efficiency is the speed-up over the episodes run alone, divided by the
workers. The model: the full protocol's
episodes (`make_jobs` with table1's settings) times the cost of their
(method, case) in the sample, over workers times the measured efficiency,
plus the serial calibration; the trial-by-trial barrier adds up to one
longest episode per trial. Needs the `cluster` extra (Dask).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import resource
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from hjb_drake.benchmark.calibration import load_calibration
from hjb_drake.benchmark.cluster import INSTALL_HINT, ClusterError, open_cluster
from hjb_drake.benchmark.episodes import Protocol
from hjb_drake.benchmark.jobs import Job, JobContext, run_job
from hjb_drake.benchmark.methods import METHOD_NAMES, make_method
from hjb_drake.benchmark.options import at_least_one
from hjb_drake.benchmark.runner import make_jobs, run_jobs
from hjb_drake.benchmark.tasks import CASES, SamplingConfig, generate_task_set
from hjb_drake.geometry.arm_spheres import make_arm_spheres
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.output_files import OUTPUTS
from hjb_drake.versions import provenance_line

# The full protocol's trials and calibration set size (table1's defaults).
FULL_TRIALS = 10
CALIBRATION_TASKS = 8
PROJECTED_WORKERS = (2, 8, 64)


def _commit() -> str:
    """The checkout's commit (``+ changes`` when the package's files differ
    from it)."""
    here = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--", "."],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "not a git checkout"
    return head + (" + changes" if dirty else "")


def _methods(calibration: Path):
    """Table I's methods, with their calibrated gains when `calibration`
    exists; and a sentence saying which."""
    methods = [make_method(name) for name in METHOD_NAMES]
    if not calibration.is_file():
        return methods, "default gains (no calibration file)"
    results = load_calibration(calibration, list(METHOD_NAMES))
    gains = [m.with_gain(r.gain) for m, r in zip(methods, results, strict=True)]
    return gains, f"the gains of `{calibration}`"


class _Clock:
    """Wall time, and the CPU time other processes took meanwhile: the
    machine's busy time (``/proc/stat``) less this process's and its
    finished children's (a pool's or a local cluster's workers count once
    they have exited). None where ``/proc/stat`` is missing."""

    def __init__(self):
        self._start = self._read()

    @staticmethod
    def _read():
        own = sum(
            getattr(resource.getrusage(who), field)
            for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
            for field in ("ru_utime", "ru_stime")
        )
        try:
            ticks = [int(x) for x in Path("/proc/stat").read_text().split()[1:9]]
        except OSError:
            busy = None
        else:
            # user nice system idle iowait irq softirq steal
            busy = sum(ticks[i] for i in (0, 1, 2, 5, 6)) / os.sysconf("SC_CLK_TCK")
        return time.perf_counter(), own, busy

    def stop(self) -> tuple[float, float | None]:
        """(wall seconds, other processes' CPU seconds) since the start."""
        wall, own, busy = (
            b - a if a is not None else None for a, b in zip(self._start, self._read())
        )
        return wall, None if busy is None else max(0.0, busy - own)


def measure(tasks: int, calibration: Path) -> dict:
    """Times the sample alone and on each engine; returns the figures."""
    kinematics = ArmKinematics(make_kinematics_plant())
    task_set = generate_task_set(kinematics, make_arm_spheres(), SamplingConfig())
    methods, gains = _methods(calibration)
    protocol = Protocol(num_trials=1)
    jobs = [
        Job(m, case, int(index), 0)
        for m in range(len(methods))
        for case in CASES
        for index in np.unique(
            np.linspace(0, len(task_set.case(case)) - 1, tasks).round()
        )
    ]
    context = JobContext(methods, task_set, protocol)
    load_before = os.getloadavg()

    # Each episode alone: the cost of its (method, case).
    cost = defaultdict(list)
    wall, foreign = {}, {}
    clock = _Clock()
    for job in jobs:
        t = time.perf_counter()
        run_job(context, job)
        cost[methods[job.method_index].name, job.case].append(time.perf_counter() - t)
    key = ("one process", 1)
    wall[key], foreign[key] = clock.stop()
    print(f"one process: {len(jobs)} episodes in {wall[key]:.1f} s")

    def run(**engine):
        return run_jobs(methods, task_set, protocol, jobs, progress=False, **engine)

    # The pool first: it forks, which must happen before Dask's threads run.
    key = ("process pool", 2)
    clock = _Clock()
    run(workers=2)
    wall[key], foreign[key] = clock.stop()
    print(f"process pool, 2 workers: {wall[key]:.1f} s")
    startup = {}
    for workers in (1, 2):
        key = ("local Dask cluster", workers)
        # (The workers' CPU time is this process's once they have exited:
        # other processes' CPU is counted from the start to the close.)
        phase = _Clock()
        with open_cluster("local", workers=workers) as cluster:
            # (Workers import pydrake on their first task: warm them first.)
            warm = [jobs[0]] * workers
            run_jobs(methods, task_set, protocol, warm, progress=False, cluster=cluster)
            startup[workers] = phase.stop()[0]
            clock = _Clock()
            run(cluster=cluster)
            wall[key], _ = clock.stop()
        foreign[key] = phase.stop()[1]
        print(
            f"local Dask cluster, {workers} workers: {wall[key]:.1f} s "
            f"(start and warm-up {startup[workers]:.1f} s)"
        )
    full = make_jobs(methods, task_set, Protocol(num_trials=FULL_TRIALS), CASES)
    counts = defaultdict(int)
    for job in full:
        counts[methods[job.method_index].name, job.case] += 1
    return {
        "jobs": len(jobs),
        "tasks": tasks,
        "gains": gains,
        "cost": dict(cost),
        "wall": wall,
        "foreign": foreign,
        "startup": startup,
        "counts": dict(counts),
        "total": len(full),
        "calibration": calibration,
        "load": (load_before, os.getloadavg()),
    }


def _calibration_episodes(calibration: Path) -> int:
    """Episodes the calibration ran (serially, in the driver): the HJB
    reference median plus every evaluation, each on the calibration set."""
    if not calibration.is_file():
        return CALIBRATION_TASKS * (1 + 4 * len(METHOD_NAMES))
    results = load_calibration(calibration, list(METHOD_NAMES))
    return CALIBRATION_TASKS * (1 + sum(len(r.history) for r in results))


def report(figures: dict) -> list[str]:
    """The page, as lines."""
    cost = {key: float(np.mean(times)) for key, times in figures["cost"].items()}
    longest = max(max(times) for times in figures["cost"].values())
    counts = figures["counts"]
    work = sum(counts[key] * cost[key] for key in counts)
    per_episode = work / figures["total"]
    calibration_episodes = _calibration_episodes(figures["calibration"])
    calibration_time = calibration_episodes * float(
        np.mean([cost[m, "regulation"] for m in METHOD_NAMES])
    )
    wall = figures["wall"]
    load = ", ".join(f"{a:.2f}/{b:.2f}" for a, b in zip(*figures["load"]))
    lines = [
        "# Scaling of the Table I protocol with workers",
        "",
        provenance_line(),
        "",
        (
            f"Generated by `python benchmarks/scaling.py --tasks {figures['tasks']}` "
            f"at commit {_commit()}: trial 0 of the {len(METHOD_NAMES)} methods "
            f"on {figures['tasks']} tasks of each case, spread over its tasks "
            f"({figures['jobs']} episodes, {figures['gains']}). Load average "
            f"(1/5/15 min) before/after: {load}; figures of a shared machine "
            "are upper bounds."
        ),
        "",
        "## Cost of an episode, alone (one process)",
        "",
        "| method | " + " | ".join(CASES) + " |",
        "|---|" + "---:|" * len(CASES),
    ]
    for method in METHOD_NAMES:
        lines.append(
            f"| {method} | "
            + " | ".join(f"{cost[method, case]:.2f} s" for case in CASES)
            + " |"
        )
    lines += [
        "",
        (
            f"Weighted by the full protocol's {figures['total']} episodes "
            f"({FULL_TRIALS} trials; per method and trial "
            + ", ".join(
                f"{counts[METHOD_NAMES[0], c] // FULL_TRIALS} {c}" for c in CASES
            )
            + f"): **{per_episode:.3f} s per episode**, {work / 3600:.2f} h of work "
            f"in all. The longest single episode of the sample: {longest:.1f} s."
        ),
        "",
        "## 1 -> 2 workers",
        "",
        (
            "| engine | workers | wall (s) | episodes / s | speed-up | efficiency "
            "| other processes' CPU (s) |"
        ),
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    efficiency = {}
    alone = wall["one process", 1]
    for engine, workers in wall:
        t = wall[engine, workers]
        speedup = alone / t
        efficiency[engine] = speedup / workers
        other = figures["foreign"][engine, workers]
        lines.append(
            f"| {engine} | {workers} | {t:.1f} | {figures['jobs'] / t:.2f} | "
            f"{speedup:.2f}× | {100 * speedup / workers:.0f} % | "
            + ("–" if other is None else f"{other:.1f}")
            + " |"
        )
    startup = figures["startup"]
    lines += [
        "",
        (
            "Speed-up and efficiency are over the first row: the episodes run "
            "one after the other in one process (what `--workers 1` does). "
            "The last column is the CPU time other programs took meanwhile "
            "(machine busy time less this run's): a clean measurement has it "
            "near 0. "
            "A local Dask cluster started and warmed up (pydrake imported, "
            f"one episode per worker) in {startup[1]:.1f} s with 1 worker, "
            f"{startup[2]:.1f} s with 2 (once per run; not in the wall times)."
        ),
        "",
        "## Expected wall time of the full protocol",
        "",
        (
            f"Model: wall = calibration + episodes × cost / (workers × "
            f"efficiency), with the efficiency at 2 workers above; the "
            f"calibration ({calibration_episodes} regulation episodes, about "
            f"{calibration_time / 60:.1f} min) runs serially in the driver "
            "whatever the engine. The trials run one after the other, so each "
            "can end with workers idle behind its longest episode: add up to "
            f"{FULL_TRIALS} × {longest:.1f} s = {FULL_TRIALS * longest / 60:.1f} "
            "min. However many workers, a run takes at least the calibration "
            f"plus that: {(calibration_time + FULL_TRIALS * longest) / 60:.1f} min."
        ),
        "",
        "| workers | process pool | local Dask cluster |",
        "|---:|---:|---:|",
    ]
    for workers in PROJECTED_WORKERS:
        cells = [
            f"{(calibration_time + work / (workers * efficiency[e])) / 60:.0f} min"
            for e in ("process pool", "local Dask cluster")
        ]
        lines.append(f"| {workers} | {cells[0]} | {cells[1]} |")
    lines += [
        "",
        (
            "The efficiency at 8 or 64 workers is assumed to be the one "
            "measured at 2 (one machine's two cores here); a cluster's "
            "network, its scheduler (about a millisecond per task) and "
            "unequal machines are not in it."
        ),
    ]
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--tasks", type=at_least_one, default=3, help="tasks per case in the sample"
    )
    parser.add_argument(
        "--calibration",
        type=Path,
        default=Path("docs/results/calibration.json"),
        help="the gains to run with (default gains when missing)",
    )
    parser.add_argument(
        "--output",
        type=Path,
        default=OUTPUTS / "scaling.md",
        help="default: outputs/scaling.md (the committed page: "
        "docs/results/scaling.md)",
    )
    args = parser.parse_args(argv)
    if importlib.util.find_spec("distributed") is None:
        print(
            f"error: this benchmark needs Dask distributed: {INSTALL_HINT}",
            file=sys.stderr,
        )
        return 2
    try:
        figures = measure(args.tasks, args.calibration)
    except ClusterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    lines = report(figures)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
