"""Counts the Drake diagrams an episode leaves alive, in a process of its own
(tests/test_memory.py runs it): nothing an earlier test left in the test
process (its module caches, fixtures, threads) can then keep or free a
diagram in its place.

    python tests/memory_probe.py CASE [CASE ...]

prints one JSON object: for each case, the diagrams alive after a warm-up
run (which fills the module-level caches and compiles the kernels) and
after one more, and, where that grew, what refers to each diagram left alive (types, two levels up)."""

import gc
import json
import sys
import warnings

from pydrake.systems.framework import DiagramBuilder, LeafSystem

from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario
from hjb_drake.apps.warehouse.run import run_warehouse
from hjb_drake.apps.warehouse.scenario import load_warehouse_scenario
from hjb_drake.benchmark.episodes import Protocol
from hjb_drake.benchmark.jobs import Job, JobContext, run_job
from hjb_drake.benchmark.methods import known_methods, make_method
from hjb_drake.benchmark.tasks import CASES as BENCHMARK_CASES
from hjb_drake.benchmark.tasks import SamplingConfig, generate_task_set
from hjb_drake.controllers import controllers
from hjb_drake.geometry.arm_spheres import make_arm_spheres
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics


class _Probe(LeafSystem):
    __slots__ = ()


def _collect() -> None:
    # Until a pass finds nothing more (a finalizer or a weak reference's
    # callback can leave garbage for the next pass).
    for _ in range(10):
        if gc.collect() == 0:
            return


def _diagrams() -> list:
    _collect()
    return [o for o in gc.get_objects() if type(o).__name__ == "Diagram"]


def _referrers(obj, ignore: set, depth: int = 3) -> list:
    """The types of what refers to `obj`, `depth` levels up (the probe's
    own lists and frames, `ignore`, left out)."""
    found = []
    referrers = gc.get_referrers(obj)
    ignore = ignore | {id(referrers)}
    for referrer in referrers:
        if id(referrer) in ignore or type(referrer).__name__ == "frame":
            continue
        entry = {"type": type(referrer).__qualname__}
        if isinstance(referrer, dict):
            entry["keys"] = [str(k) for k in list(referrer)[:8]]
        if depth > 1:
            entry["referred_by"] = _referrers(referrer, ignore, depth - 1)
        found.append(entry)
    return found


def _episode(name: str, controller=None, plant_mode: str | None = None):
    scenario = load_scenario("scenarios.yaml", name)
    scenario.duration = 0.1
    if controller is not None:
        scenario.controller = controller
    if plant_mode is not None:
        scenario.plant.mode = plant_mode
    return lambda: run_scenario(scenario)


def _benchmark_jobs():
    # Each run: one job of every benchmark method, each on its own case,
    # as the benchmark runner runs them in a worker process.
    kinematics = ArmKinematics(make_kinematics_plant())
    task_set = generate_task_set(kinematics, make_arm_spheres(), SamplingConfig())
    protocol = Protocol(num_trials=1, regulation_duration=0.1, tracking_duration=0.1)
    methods = [make_method(name) for name in known_methods()]
    context = JobContext(methods, task_set, protocol)
    jobs = [
        Job(m, BENCHMARK_CASES[m % len(BENCHMARK_CASES)], 0, 0)
        for m in range(len(methods))
    ]

    def run():
        for job in jobs:
            run_job(context, job)

    return run


def _pick(name: str):
    scenario = load_warehouse_scenario("warehouse.yaml", name)
    scenario.duration = 0.2
    return lambda: run_warehouse(scenario)


_KEPT = []


def _keeping():
    # A run that keeps its diagram (the probe's own check that it can fail).
    def run():
        builder = DiagramBuilder()
        builder.AddSystem(_Probe())
        _KEPT.append(builder.Build())

    return run


CASES = {
    "kept_alive": _keeping,
    "regulation": lambda: _episode("regulation"),
    "regulation_dynamic": lambda: _episode("regulation", plant_mode="dynamic"),
    "tracking_circle": lambda: _episode("tracking_circle"),
    # Every controller kind a scenario can name.
    **{
        f"regulation_obstacle_{config.__name__}": (
            lambda config=config: _episode("regulation_obstacle", config())
        )
        for config in [spec.config_type for spec in controllers()]
    },
    "table_pick": lambda: _pick("table_pick"),
    "conveyor_pick": lambda: _pick("conveyor_pick"),
    "benchmark_jobs": _benchmark_jobs,
}


def measure(case: str) -> dict:
    run = CASES[case]()
    run()
    before = {id(d) for d in _diagrams()}
    run()
    left = [d for d in _diagrams() if id(d) not in before]
    return {
        "before": len(before),
        "after": len(before) + len(left),
        "referrers": [_referrers(d, {id(left)}) for d in left[:1]],
    }


def main(cases: list[str]) -> None:
    warnings.simplefilter("ignore")
    results = {case: measure(case) for case in cases}
    print(json.dumps({"cases": results}))


if __name__ == "__main__":
    main(sys.argv[1:])
