"""Resident memory over a long loop of episodes in one process, for each
long-running path a user drives from Python: a ``run_scenario`` sweep on
either plant, a loop over every controller kind, the warehouse's
``run_warehouse`` and the benchmark runner in-process (no worker
recycling). Writes ``docs/results/memory.md``: one section per toolchain
(Python and drake version), kept from earlier runs on other toolchains, so
that running it under each interpreter fills the page.

    python benchmarks/memory.py [--episodes 250] [--first 50]
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario
from hjb_drake.apps.warehouse.run import run_warehouse
from hjb_drake.apps.warehouse.scenario import load_warehouse_scenario
from hjb_drake.benchmark.episodes import Protocol
from hjb_drake.benchmark.methods import known_methods, make_method
from hjb_drake.benchmark.runner import make_jobs, run_jobs
from hjb_drake.benchmark.tasks import SamplingConfig, generate_task_set
from hjb_drake.controllers import controllers
from hjb_drake.geometry.arm_spheres import make_arm_spheres
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.versions import drake_version, software_versions

# Simulated seconds an episode of every path (the sweep: 0.5 s).
EPISODE_DURATION = 0.5

# Every controller kind a scenario can name.
CONTROLLER_KINDS = [spec.config_type for spec in controllers()]


@dataclass
class Loop:
    """One loop: its key (for ``--paths``), its name as the page shows it,
    and what it runs (`run(start, stop)` runs episodes start..stop-1, so
    that a path whose API takes a batch, the benchmark runner, gets one
    call per reading)."""

    key: str
    name: str
    description: str
    run: Callable[[int, int], None]


def _each(episode: Callable[[int], object]) -> Callable[[int, int], None]:
    def run(start: int, stop: int) -> None:
        for i in range(start, stop):
            episode(i)

    return run


def _sweep(plant_mode: str) -> Callable[[int, int], None]:
    scenario = load_scenario("scenarios.yaml", "regulation")
    scenario.plant.mode = plant_mode
    scenario.duration = EPISODE_DURATION
    return _each(lambda i: run_scenario(scenario))


def _controllers() -> Callable[[int, int], None]:
    kinds = CONTROLLER_KINDS
    scenario = load_scenario("scenarios.yaml", "regulation_obstacle")
    scenario.duration = EPISODE_DURATION

    def episode(i: int) -> None:
        scenario.controller = kinds[i % len(kinds)]()
        run_scenario(scenario)

    return _each(episode)


def _warehouse() -> Callable[[int, int], None]:
    scenarios = [
        load_warehouse_scenario("warehouse.yaml", name)
        for name in ("table_pick", "conveyor_pick")
    ]
    for scenario in scenarios:
        scenario.duration = EPISODE_DURATION
    return _each(lambda i: run_warehouse(scenarios[i % len(scenarios)]))


def _benchmark(episodes: int) -> Callable[[int, int], None]:
    # Table I's task set and every method, one job after another in this
    # process (one worker: the runner runs the jobs itself).
    kinematics = ArmKinematics(make_kinematics_plant())
    task_set = generate_task_set(kinematics, make_arm_spheres(), SamplingConfig())
    protocol = Protocol(
        num_trials=episodes,
        regulation_duration=EPISODE_DURATION,
        tracking_duration=EPISODE_DURATION,
    )
    methods = [make_method(name) for name in known_methods()]
    jobs = make_jobs(methods, task_set, protocol, max_tasks=1)[:episodes]

    def run(start: int, stop: int) -> None:
        run_jobs(
            methods, task_set, protocol, jobs[start:stop], workers=1, progress=False
        )

    return run


def make_paths(episodes: int) -> list[Loop]:
    return [
        Loop(
            "sweep",
            "run_scenario, kinematic",
            '`run_scenario(load_scenario("scenarios.yaml", "regulation"))`, '
            "kinematic plant",
            _sweep("kinematic"),
        ),
        Loop(
            "dynamic",
            "run_scenario, dynamic",
            "the same sweep on the dynamic plant",
            _sweep("dynamic"),
        ),
        Loop(
            "controllers",
            "every controller",
            f"`regulation_obstacle` with each of the {len(CONTROLLER_KINDS)} "
            "controller kinds in turn ("
            + ", ".join(kind.__name__ for kind in CONTROLLER_KINDS)
            + ")",
            _controllers(),
        ),
        Loop(
            "warehouse",
            "run_warehouse",
            "`table_pick` and `conveyor_pick` in turn",
            _warehouse(),
        ),
        Loop(
            "benchmark",
            "benchmark runner",
            "`run_jobs(..., workers=1)` over Table I's methods and cases, "
            "in this process, no worker recycling",
            _benchmark(episodes),
        ),
    ]


def resident_megabytes() -> float:
    """This process's current resident set size, MB (Linux's
    /proc/self/statm)."""
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _collect() -> None:
    for _ in range(10):
        if gc.collect() == 0:
            return


def diagrams_alive() -> int:
    _collect()
    return sum(type(o).__name__ == "Diagram" for o in gc.get_objects())


def measure(loop: Loop, marks: list[int]) -> dict:
    """Runs `loop` up to each of `marks` (episode counts, ascending) and
    reads the resident memory there, after a full garbage collection."""
    started = time.perf_counter()
    resident, done = [], 0
    diagrams_at_first = None
    for mark in marks:
        loop.run(done, mark)
        done = mark
        _collect()
        resident.append(resident_megabytes())
        if diagrams_at_first is None:
            diagrams_at_first = diagrams_alive()
    return {
        "path": loop.name,
        "description": loop.description,
        "marks": marks,
        "resident_mb": resident,
        "diagrams_kept": diagrams_alive() - diagrams_at_first,
        "seconds": time.perf_counter() - started,
    }


def _section(toolchain: str, command: str, results: list[dict]) -> str:
    marks = results[0]["marks"]
    first, last = marks[0], marks[-1]
    header = (
        "| path | "
        + " | ".join(f"RSS at {m} (MB)" for m in marks)
        + f" | growth {first} → {last} (MB) | per episode (kB) "
        + f"| diagrams alive from episodes {first + 1}-{last} | wall (s) |"
    )
    when = time.strftime("%Y-%m-%d", time.gmtime())
    lines = [
        f"## {toolchain}",
        "",
        f"`{command}` on {software_versions()}, {when}.",
        "",
        header,
        "|" + "---|" * (len(marks) + 5),
    ]
    for r in results:
        growth = r["resident_mb"][-1] - r["resident_mb"][0]
        lines.append(
            f"| {r['path']} | "
            + " | ".join(f"{x:.0f}" for x in r["resident_mb"])
            + f" | {growth:+.1f} | {growth * 1024 / (last - first):+.0f} "
            f"| {r['diagrams_kept']} | {r['seconds']:.0f} |"
        )
    lines += ["", "Paths:", ""]
    lines += [f"- {r['path']}: {r['description']}" for r in results]
    return "\n".join(lines)


INTRO = """\
# Memory over a long loop in one process

What one Python process keeps of each episode, on the loops a user drives
from Python: {last} episodes of {duration} s simulated time each, resident
memory (RSS) read after a full garbage collection. The first {first}
episodes fill the module caches, the compiled kernels and the allocator's
arenas; what the process gains after them is what a longer loop would keep
gaining. The target (issue 37): at most 20 MB from episode 50 to 250,
on both ends of the supported Drake range.

Before the fix (main at 3e89cb6), drake 1.51 on Python 3.11 kept every
episode's diagram alive, about 2 MB an episode (+410 MB from episode 50 to
250 of the kinematic sweep); the benchmark runner replaced its worker
processes every 400 episodes to bound it. The cause was in no reference of
ours. On pydrake 1.51 (pybind11) with Python 3.11, the garbage collector
visits the `__dict__` of an instance of a Python subclass of `LeafSystem`
(or `Diagram`) twice: `gc.get_referents(system)` lists the same dict two
times. The collector then counts one reference more than there is, takes
the dict for one held from outside, and never frees a cycle through the
system: a bare `s = MySystem(); s.me = s` lives on. `DiagramBuilder.AddSystem`
and `Build` link the builder, each system and the diagram in such a cycle
(pydrake's `ref_cycle`, which counts on the collector), so every diagram
holding a Python system stayed alive, with its plant, SceneGraph, contexts
and logs. The smallest reproduction, a diagram of one `class
Plain(LeafSystem): pass` built, given a context and dropped, 2000 times:
60 kB an iteration kept, every system alive; the same class with
`__slots__ = ()`: 0.3 kB an iteration, none alive. (A subclass that
declares no slots gets an instance-dict slot of its own although the base,
a pybind11 class with dynamic attributes, already has CPython 3.11's
managed dict; the slots keep the base's dict only, visited once.) drake
1.58 (nanobind) frees both, and so, measured on main before, does drake
1.51 on Python 3.10.

The fix: every system class of hjb_drake declares `__slots__ = ()`
(tests/test_memory.py checks each class, and that an episode of every path
and every controller kind leaves no diagram alive, on both Drake versions).
A system class of your own, run in a long loop on drake 1.51 with Python
3.11, needs the same line, on every subclass, or each diagram holding one
stays alive. The benchmark runner no longer replaces its worker processes;
`run_jobs(episodes_per_process=...)` still does on request, for such
systems.

Generated by `python benchmarks/memory.py` once under each interpreter;
each run replaces its own toolchain's section and keeps the others. Wall
times are of a machine shared with other jobs (a load of 7 to 10 on its 2
cores): read the memory, not the seconds.
"""


def _toolchain() -> str:
    return f"Python {platform.python_version()}, drake {drake_version()}"


def _sections(page: str) -> dict[str, str]:
    """The toolchain sections of a page this wrote, by toolchain."""
    sections, key = {}, None
    for line in page.splitlines():
        if line.startswith("## Python "):
            key = line[3:]
            sections[key] = []
        if key is not None:
            sections[key].append(line)
    return {key: "\n".join(lines).strip() for key, lines in sections.items()}


def write_page(
    output: Path, toolchain: str, section: str, first: int, last: int
) -> None:
    """Writes the page with `section` as `toolchain`'s, the other
    toolchains' sections kept from the page `output` holds."""
    sections = _sections(output.read_text()) if output.exists() else {}
    sections[toolchain] = section
    text = INTRO.format(duration=EPISODE_DURATION, first=first, last=last)
    body = "\n\n".join(sections[k] for k in sorted(sections))
    output.write_text(text + "\n" + body + "\n")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=250)
    parser.add_argument("--first", type=int, default=50, help="first reading")
    parser.add_argument(
        "--paths",
        default="",
        help="comma-separated keys: sweep, dynamic, controllers, warehouse, "
        "benchmark (default: all)",
    )
    parser.add_argument("--output", type=Path, default=Path("docs/results/memory.md"))
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    step = max(1, (args.episodes - args.first) // 4)
    marks = [*range(args.first, args.episodes, step), args.episodes]
    wanted = {name.strip() for name in args.paths.split(",") if name.strip()}
    results = []
    for loop in make_paths(args.episodes):
        if wanted and loop.key not in wanted:
            continue
        result = measure(loop, marks)
        print(json.dumps(result), flush=True)
        results.append(result)
    command = "python benchmarks/memory.py" + "".join(
        f" {a}" for a in (argv if argv is not None else sys.argv[1:])
    )
    section = _section(_toolchain(), command, results)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    write_page(args.output, _toolchain(), section, args.first, args.episodes)
    print(section)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
