"""Where Table I's time goes: each method's share of its episodes' wall
time, and the share of the baselines' own algorithms (a QP, a planner, a
critic), timed where the controllers call them.

``benchmarks/performance.py`` prints the table. Its episodes are Table I's
(its task set and protocol, one trial) in Table I's proportions: as many
regulation and obstacle tasks as asked, one task of each tracking case (the
full protocol runs 1250 + 1250 episodes of a method to 130 + 120), one after
the other in this process.
"""

from __future__ import annotations

import contextlib
import functools
import time
from collections.abc import Iterator

from hjb_drake.benchmark.episodes import Protocol
from hjb_drake.benchmark.jobs import JobContext, run_job
from hjb_drake.benchmark.methods import METHOD_NAMES, make_method
from hjb_drake.benchmark.runner import make_jobs
from hjb_drake.benchmark.tasks import SamplingConfig, generate_task_set
from hjb_drake.control.baselines import adp, drake_diffik, rnn, rrt_kdl, stomp
from hjb_drake.geometry.arm_spheres import make_arm_spheres
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics

# The baselines' own algorithms: (method, what it is, where the controller
# looks it up, its name there). Each is looked up at every call, so timing
# it there times every call.
ALGORITHMS = (
    ("rnn", "the QP network (solve_qp_rnn)", rnn, "solve_qp_rnn"),
    ("adp", "the critic's integration (integrate_critic)", adp, "integrate_critic"),
    (
        "rrt_kdl",
        "RRT-Connect and OMPL's simplifier (rrt_connect_path)",
        rrt_kdl,
        "rrt_connect_path",
    ),
    ("stomp", "the STOMP optimization (plan_path)", stomp.StompController, "plan_path"),
    (
        "drake_diffik",
        "Drake's QP (DoDifferentialInverseKinematics)",
        drake_diffik,
        "DoDifferentialInverseKinematics",
    ),
)


@contextlib.contextmanager
def timed_calls(owner, name: str, totals: dict, key: str) -> Iterator[None]:
    """Inside, every call of ``owner.name`` adds its wall time to
    ``totals[key]``; the attribute is restored on leaving."""
    original = getattr(owner, name)

    @functools.wraps(original)
    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            totals[key] += time.perf_counter() - start

    setattr(owner, name, timed)
    try:
        yield
    finally:
        setattr(owner, name, original)


def table1_time_shares(regulation_tasks: int) -> tuple[dict, dict, int]:
    """Runs every Table I method on `regulation_tasks` tasks of each
    regulation case and one of each tracking case (one trial); returns
    (wall seconds by method, seconds of each method's own algorithm by
    method, episodes)."""
    kinematics = ArmKinematics(make_kinematics_plant())
    task_set = generate_task_set(kinematics, make_arm_spheres(), SamplingConfig())
    protocol = Protocol(num_trials=1)
    methods = [make_method(name) for name in METHOD_NAMES]
    jobs = make_jobs(
        methods,
        task_set,
        protocol,
        ["regulation", "regulation_obstacle"],
        max_tasks=regulation_tasks,
    ) + make_jobs(
        methods, task_set, protocol, ["tracking_slow", "tracking_fast"], max_tasks=1
    )
    wall, algorithm = time_jobs(methods, task_set, protocol, jobs)
    return wall, algorithm, len(jobs)


def time_jobs(methods, task_set, protocol, jobs) -> tuple[dict, dict]:
    """Runs `jobs` one after the other in this process; returns (wall
    seconds by method name, seconds of the baselines' own algorithms by
    method name, zero for those that did not run)."""
    context = JobContext(methods, task_set, protocol)
    wall = {method.name: 0.0 for method in methods}
    algorithm = {method: 0.0 for method, *_ in ALGORITHMS}
    with contextlib.ExitStack() as stack:
        for method, _, owner, name in ALGORITHMS:
            stack.enter_context(timed_calls(owner, name, algorithm, method))
        for job in jobs:
            start = time.perf_counter()
            run_job(context, job)
            wall[methods[job.method_index].name] += time.perf_counter() - start
    return wall, algorithm


def time_share_lines(regulation_tasks: int) -> list[str]:
    """The markdown table of `table1_time_shares`."""
    wall, algorithm, episodes = table1_time_shares(regulation_tasks)
    total = sum(wall.values())
    what = {method: label for method, label, *_ in ALGORITHMS}
    header = (
        "| method | wall (s) | share of the whole | its own algorithm | "
        "algorithm (s) | share of the whole |"
    )
    lines = [header, "|---|---|---|---|---|---|"]
    for method in sorted(wall, key=wall.get, reverse=True):
        row = f"| {method} | {wall[method]:.1f} | {100 * wall[method] / total:.1f} % |"
        if method in algorithm:
            seconds = algorithm[method]
            row += f" {what[method]} | {seconds:.1f} | {100 * seconds / total:.1f} % |"
        else:
            row += " | | |"
        lines.append(row)
    hjb = wall.get("hjb", 0.0) + wall.get("hjb_reach", 0.0)
    own = sum(algorithm.values())
    note = (
        f"{episodes} episodes of Table I (its task set and protocol, one trial; "
        f"{regulation_tasks} regulation and {regulation_tasks} obstacle tasks, "
        "one of each tracking case: at 10, the full protocol's proportions of "
        "1250 + 1250 to 130 + 120), one after the other in one process: "
        f"{total:.1f} s, {total / episodes:.2f} s an episode. The HJB laws (hjb "
        f"and hjb_reach) take {100 * hjb / total:.1f} % of it: the most a faster "
        "HJB update can save of Table I's time. The baselines' own algorithms "
        f"take {100 * own / total:.1f} %; the rest is each controller's "
        "per-step Python around them and the simulation."
    )
    lines += ["", note]
    return lines
