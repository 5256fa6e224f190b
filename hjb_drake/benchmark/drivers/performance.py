"""Performance, measured: the control step against Drake's differential IK
and the baselines, simulation speed, growth with obstacles and workers.

    python benchmarks/performance.py --output docs/performance.md
    python benchmarks/performance.py --quick    # fewer samples, same tables

Run by hand on a quiet machine; every figure of one table comes from the
same run, so compare them as ratios (the absolute times move with the
machine's load).

What is timed:
- one controller update: the callback Drake's Simulator calls every period
  (read the inputs, kinematics, the law, the saturation, write the state),
  on the same sampled states for every controller; and, on those states,
  the HJB law alone (``laws.hjb_command``) and Drake's
  ``DoDifferentialInverseKinematics`` QP alone;
- the real-time factor of the 10 s ``regulation`` and ``tracking_circle``
  scenarios in both plant modes (simulated seconds per wall second, the
  whole run_scenario: build, simulate, score), and of the minimal pydrake
  loop of the same regulation (``hjb_drake.benchmark.minimal_loop``), in
  the same run: their ratio is the figure to read;
- the step time against the number of obstacles, for the paper's
  end-effector cost, the observer's whole-arm SceneGraph query and the
  hjb_avoid law;
- benchmark throughput (episodes per second) with 1 and 2 workers;
- where Table I's time goes: each method's share of a sample of its
  episodes in Table I's proportions, and the baselines' own algorithms'
  (``hjb_drake.benchmark.time_shares``);
- a profile of one regulation episode: where its time goes.
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import io
import os
import pstats
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydrake.multibody.inverse_kinematics import DoDifferentialInverseKinematics
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from hjb_drake.apps.episode.diagram import build_diagram
from hjb_drake.apps.episode.preflight import run_preflight
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario
from hjb_drake.apps.episode.targets import target_path
from hjb_drake.benchmark.episodes import Protocol
from hjb_drake.benchmark.jobs import Job, JobContext, run_job
from hjb_drake.benchmark.methods import make_method
from hjb_drake.benchmark.minimal_loop import MinimalHjbController, run_minimal_loop
from hjb_drake.benchmark.runner import (
    make_jobs,
    run_jobs,
)
from hjb_drake.benchmark.tasks import SamplingConfig, generate_task_set
from hjb_drake.benchmark.time_shares import time_share_lines
from hjb_drake.control import laws
from hjb_drake.control.avoid import AvoidanceConfig, hjb_avoid_velocity
from hjb_drake.control.baselines import BASELINE_CONFIGS
from hjb_drake.control.baselines.drake_diffik import (
    desired_spatial_velocity,
    make_parameters,
)
from hjb_drake.control.configs import HjbAvoidConfig, HjbConfig, HjbReachConfig
from hjb_drake.control.gains import resolve_gains
from hjb_drake.control.laws import DEFAULT_CONTROL_PERIOD
from hjb_drake.control.ours import make_hjb_controller
from hjb_drake.control.registry import ControllerContext, make_controller
from hjb_drake.geometry.arm_spheres import make_arm_spheres
from hjb_drake.geometry.shapes import pack_obstacles
from hjb_drake.model.arm import add_ur10_model, make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.output_files import OUTPUTS
from hjb_drake.resources import EPISODE_SCENARIOS
from hjb_drake.sim.configs import CollisionCostConfig, SphereObstacle
from hjb_drake.sim.station import add_obstacle_geometry, arm_geometry_ids
from hjb_drake.systems import CollisionCostObserver
from hjb_drake.task_space import pose_error, rigid_transform_from_pose
from hjb_drake.versions import provenance_line

PERIOD = DEFAULT_CONTROL_PERIOD


def sample_states(kinematics: ArmKinematics, count: int, seed: int = 3):
    """Joint configurations inside the limits, away from singularities, and
    targets 5-30 cm / up to 0.5 rad away (the pose of a nearby q)."""
    rng = np.random.default_rng(seed)
    lower, upper = kinematics.position_limits()
    lower, upper = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
    states = []
    while len(states) < count:
        q = rng.uniform(lower, upper)
        if np.linalg.svd(kinematics.jacobian(q), compute_uv=False)[-1] < 0.05:
            continue
        X_r = kinematics.pose(q + rng.normal(0.0, 0.15, q.size))
        distance = np.linalg.norm(kinematics.pose(q)[:3] - X_r[:3])
        if 0.05 <= distance <= 0.3:
            states.append((q, X_r))
    return states


# The minimal loop's controller update on the machine where issue 15 set
# the absolute per-update targets (35 µs there, with the HJB update at
# 292 µs): what "≤ 40 µs" and "≤ 150 µs" are multiples of.
ISSUE_MINIMAL_UPDATE_US = 35.0


def percentiles(seconds) -> tuple[float, float]:
    """(median, p99) in microseconds."""
    micro = 1e6 * np.asarray(seconds, dtype=float)
    return float(np.median(micro)), float(np.percentile(micro, 99))


def time_each(call, items, repeats: int) -> np.ndarray:
    """Wall time of `call(item)` for every item, `repeats` rounds."""
    times = []
    for _ in range(repeats):
        for item in items:
            start = time.perf_counter()
            call(item)
            times.append(time.perf_counter() - start)
    return np.array(times)


def alternated_rounds(passes: dict, rounds: int) -> dict[str, np.ndarray]:
    """Runs every pass (a callable timing something once over its items and
    returning those times) `rounds` times, round after round with the passes
    one after the other inside each; returns each pass's times of all
    rounds, by name. Compared figures timed so share the machine's slow and
    fast moments. Each timed pass follows an untimed one of its own, so
    every figure is timed warm (its code and data in the caches), not after
    another pass's."""
    times = {name: [] for name in passes}
    for _ in range(rounds):
        for name, run in passes.items():
            run()
            times[name].append(run())
    return {name: np.concatenate(each) for name, each in times.items()}


def controller_update_timer(controller):
    """A callable timing one update of a JointVelocityController at a state:
    the inputs are fixed on a context of its own and the update callback
    Drake's Simulator calls at each tick runs on it."""
    context = controller.CreateDefaultContext()
    state = context.get_mutable_state()
    ports = {
        name: controller.GetInputPort(name)
        for name in (
            "estimated_state",
            "desired_pose",
            "desired_twist",
            "collision_cost",
        )
    }
    n = controller.kinematics.num_positions
    ports["desired_twist"].FixValue(context, np.zeros(6))
    ports["collision_cost"].FixValue(context, [0.0])

    def prepare(item):
        q, X_r = item
        ports["estimated_state"].FixValue(context, np.concatenate([q, np.zeros(n)]))
        ports["desired_pose"].FixValue(context, X_r)

    def update(_):
        # (The same callback the Simulator's periodic event runs.)
        controller._update(context, state)

    return prepare, update


def controller_pass(controller, states) -> Callable[[], np.ndarray]:
    """A pass timing one update of `controller` at each of `states` (its
    context is built once, here; each call of the pass returns the times)."""
    prepare, update = controller_update_timer(controller)

    def run() -> np.ndarray:
        times = []
        for item in states:
            prepare(item)
            start = time.perf_counter()
            update(item)
            times.append(time.perf_counter() - start)
        return np.array(times)

    return run


def time_controller(controller, states, repeats) -> np.ndarray:
    run = controller_pass(controller, states)
    return np.concatenate([run() for _ in range(repeats)])


def midway_pass(config, kinematics, spheres, states) -> Callable[[], np.ndarray]:
    """A pass timing an obstacle-aware controller's update (`config`:
    hjb_avoid's or hjb_reach's) with one 5 cm sphere midway between the
    end effector and the target (the benchmark's obstacle case: the law's
    full path, the obstacle watched), one controller per state, each built
    once, here."""
    timers = []
    for q, X_r in states:
        midpoint = 0.5 * (kinematics.pose(q)[:3] + X_r[:3])
        obstacle = SphereObstacle(name="midway", center=midpoint.tolist(), radius=0.05)
        context = ControllerContext(
            kinematics, [obstacle], CollisionCostConfig(), lambda: spheres
        )
        prepare, update = controller_update_timer(make_controller(config, context))
        prepare((q, X_r))
        timers.append(update)

    def run() -> np.ndarray:
        times = []
        for update in timers:
            start = time.perf_counter()
            update(None)
            times.append(time.perf_counter() - start)
        return np.array(times)

    return run


AVOID_ROW = "hjb_avoid controller update, 1 obstacle midway"


def step_table(kinematics, spheres, states, repeats) -> list[str]:
    Q, R = resolve_gains("default")
    limits = kinematics.velocity_limits()
    law_inputs = []
    for q, X_r in states:
        X, J = kinematics.pose_and_jacobian(q)
        law_inputs.append((J, pose_error(X, X_r)))
    plant = kinematics.plant
    plant_context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName("tool0")
    parameters = make_parameters(BASELINE_CONFIGS["drake_diffik"](), kinematics)

    def diffik(item):
        q, X_r = item
        plant.SetPositions(plant_context, q)
        X = kinematics.pose(q)
        V = desired_spatial_velocity(pose_error(X, X_r), np.zeros(6), 3.0, 3.0)
        DoDifferentialInverseKinematics(plant, plant_context, V, frame, parameters)

    controllers = {
        name: make_controller(
            config_type(),
            ControllerContext(kinematics, [], CollisionCostConfig(), lambda: spheres),
        )
        for name, config_type in BASELINE_CONFIGS.items()
    }
    hjb = make_hjb_controller(HjbConfig(), kinematics)
    midway = states[: max(2, len(states) // 10)]
    # The rows the ratios below compare, in alternated rounds (a pass of each
    # over the states, then the next round): a machine that slows down for a
    # while slows them alike.
    compared = alternated_rounds(
        {
            "HJB law alone (laws.hjb_command)": lambda: time_each(
                lambda item: laws.hjb_command(
                    item[0], item[1], Q, R, limits, period=PERIOD
                ),
                law_inputs,
                1,
            ),
            "DoDifferentialInverseKinematics alone (QP)": lambda: time_each(
                diffik, states, 1
            ),
            # (Each pass's controllers and contexts built once, not per round.)
            "minimal loop's controller update (the yardstick)": minimal_update_pass(
                kinematics, states
            ),
            "HJB controller update": controller_pass(hjb, states),
            "drake_diffik controller update": controller_pass(
                controllers["drake_diffik"], states
            ),
            # (A tenth of the states: a controller each.)
            AVOID_ROW: midway_pass(HjbAvoidConfig(), kinematics, spheres, midway),
        },
        repeats,
    )
    rows = {
        name: compared[name]
        for name in (
            "HJB law alone (laws.hjb_command)",
            "DoDifferentialInverseKinematics alone (QP)",
            "minimal loop's controller update (the yardstick)",
            "HJB controller update",
        )
    }
    for name, controller in controllers.items():
        # Planners (RRT, STOMP) plan at their first tick for a target; every
        # state here has its own target, so what is timed for them is a plan
        # plus a tick. Their per-tick cost while following is in Table I's
        # compute-time column.
        key = f"{name} controller update"
        rows[key] = (
            compared[key] if key in compared else time_controller(controller, states, 1)
        )
    rows[AVOID_ROW] = compared[AVOID_ROW]
    reach = midway_pass(HjbReachConfig(), kinematics, spheres, midway)
    rows["hjb_reach controller update, 1 obstacle midway"] = np.concatenate(
        [reach() for _ in range(repeats)]
    )
    diffik_update = np.median(rows["drake_diffik controller update"])
    diffik_qp = np.median(rows["DoDifferentialInverseKinematics alone (QP)"])
    hjb_update = np.median(rows["HJB controller update"])
    lines = [
        "| step | median (µs) | p99 (µs) | median / HJB update |",
        "|---|---|---|---|",
    ]
    for name, times in rows.items():
        median, p99 = percentiles(times)
        lines.append(
            f"| {name} | {median:.0f} | {p99:.0f} | {np.median(times) / hjb_update:.2f} |"
        )
    law = np.median(rows["HJB law alone (laws.hjb_command)"])
    p99 = percentiles(rows["HJB controller update"])[1]
    # (Medians in µs, as the table prints them.)
    minimal = percentiles(rows["minimal loop's controller update (the yardstick)"])[0]
    hjb_median = percentiles(rows["HJB controller update"])[0]
    avoid = percentiles(rows[AVOID_ROW])[0]
    verdict = (
        f"HJB update against Drake's DiffIK: the DiffIK controller update takes "
        f"{diffik_update / hjb_update:.2f}× the HJB controller update, the bare "
        f"DiffIK QP {diffik_qp / law:.1f}× the bare HJB law (target: at least 3×). "
        f"The HJB update uses {100 * hjb_update / PERIOD:.1f} % of the 8 ms period "
        f"(p99: {100e-6 * p99 / PERIOD:.1f} %)."
    )
    # The issue's absolute targets were set on a machine where this
    # yardstick took ISSUE_MINIMAL_UPDATE_US: read on this machine, as
    # multiples of it.
    yardstick = (
        f"Against the yardstick (the minimal loop's update, {minimal:.0f} µs "
        f"here): the HJB update {hjb_median / minimal:.2f}×, hjb_avoid's "
        f"{avoid / minimal:.2f}×. The targets of ≤ 40 µs and ≤ 150 µs were set "
        f"where the yardstick took {ISSUE_MINIMAL_UPDATE_US:.0f} µs: "
        f"{40 / ISSUE_MINIMAL_UPDATE_US:.2f}× and "
        f"{150 / ISSUE_MINIMAL_UPDATE_US:.2f}× of it, {40 / ISSUE_MINIMAL_UPDATE_US * minimal:.0f} "
        f"and {150 / ISSUE_MINIMAL_UPDATE_US * minimal:.0f} µs on this machine."
    )
    lines += ["", verdict, "", yardstick]
    return lines


def minimal_update_pass(kinematics, states) -> Callable[[], np.ndarray]:
    """A pass timing the minimal loop's controller update
    (``MinimalHjbController``: eq. (16) and a saturation, nothing else) at
    each state, each on a controller and context of its own, built once
    here: the machine's yardstick for the per-update figures."""
    Q, R = resolve_gains("default")
    updates = []
    for q, X_r in states:
        controller = MinimalHjbController(
            kinematics.plant,
            rigid_transform_from_pose(X_r),
            Q,
            R,
            PERIOD,
            kinematics.num_positions,
        )
        context = controller.CreateDefaultContext()
        controller.get_input_port().FixValue(context, q)
        updates.append((controller, context, context.get_mutable_discrete_state()))

    def run() -> np.ndarray:
        times = []
        for controller, context, state in updates:
            start = time.perf_counter()
            controller._update(context, state)
            times.append(time.perf_counter() - start)
        return np.array(times)

    return run


def _best_wall_times(runs: dict, repeats: int) -> dict[str, float]:
    """The shortest of `repeats` wall times of each of `runs` (name ->
    callable), alternated: one run of each, then the next round (the least
    disturbed by the rest of a shared machine, and disturbed alike)."""
    times = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - start)
    return {name: min(each) for name, each in times.items()}


def loop_table(duration: float, repeats: int) -> list[str]:
    """Our whole episode (build, simulate, score; the start is given)
    against the minimal pydrake loop (``hjb_drake.benchmark.minimal_loop``)
    in the same run, alternated, best of `repeats` each.

    Against the minimal loop, ours runs what the minimal loop runs: the
    paper's law, no command stage. The product's defaults (the packaged
    scenarios' hjb_reach; the stage and its latency predictor on the dynamic
    plant) get rows of their own."""
    Q, R = resolve_gains("default")
    header = (
        "| scenario | law | plant | stage | simulated (s) | ours: wall (s) | "
        "ours: real-time factor | minimal loop: wall (s) | minimal: real-time "
        "factor | ours / minimal speed | target |"
    )
    lines = [header, "|---|---|---|---|---|---|---|---|---|---|---|"]
    targets = {"kinematic": "≥ 100× and ≥ 0.5", "dynamic": "≥ 0.7"}
    build_share = []
    for name in ("regulation", "tracking_circle"):
        for mode in ("kinematic", "dynamic"):
            for like_minimal in (True, False):
                scenario = load_scenario(EPISODE_SCENARIOS, name)
                scenario.plant.mode = mode
                scenario.duration = duration
                if like_minimal:
                    scenario.controller = HjbConfig()
                    scenario.command_stage.enabled = False
                law = type(scenario.controller).__name__
                stage = "on" if scenario.command_stage.is_on(scenario.plant) else "off"
                preflight = run_preflight(scenario)
                runs = {
                    "ours": lambda s=scenario, p=preflight: run_scenario(s, preflight=p)
                }
                compared = name == "regulation" and like_minimal
                if compared:
                    X_WR = rigid_transform_from_pose(
                        target_path(scenario.target).pose()
                    )
                    runs["minimal"] = lambda m=mode, q0=preflight.q0, X=X_WR: (
                        run_minimal_loop(m, q0, X, Q, R, PERIOD, duration)
                    )
                    runs["build"] = lambda s=scenario: build_diagram(s)
                best = _best_wall_times(runs, repeats)
                ours = best["ours"]
                row = f"| {name} | {law} | {mode} | {stage} | {duration:g} | "
                row += f"{ours:.3f} | {duration / ours:.1f}× |"
                if not compared:
                    lines.append(row + " | | | |")
                    continue
                minimal = best["minimal"]
                build_share.append((mode, best["build"], ours))
                lines.append(
                    row + f" {minimal:.3f} | {duration / minimal:.1f}× "
                    f"| {minimal / ours:.2f} | {targets[mode]} |"
                )
    note = (
        "Ours is `run_scenario` with the start given (the preflight IK is not "
        "timed): build, simulate, score. The minimal loop is the same "
        "regulation with the paper's law and no guards, diagnostics, faults, "
        "stage or score (`hjb_drake/benchmark/minimal_loop.py`); ours is "
        "compared with it on the same law with the stage off. Speed ratio = "
        "minimal wall time / ours."
    )
    lines += [
        "",
        note,
        "",
        "Trials as contexts of one built diagram would save at most the "
        "build: "
        + "; ".join(
            f"{mode}, {1e3 * build:.1f} ms of a {ours:.2f} s episode "
            f"({100 * build / ours:.1f} %)"
            for mode, build, ours in build_share
        )
        + ".",
    ]
    return lines


def obstacle_field(count: int, seed: int = 5) -> list[SphereObstacle]:
    """`count` 2 cm spheres scattered 0.8-1.4 m from the base (away from
    the sampled arm states, so the costs are evaluated, not saturated)."""
    rng = np.random.default_rng(seed)
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    radii = rng.uniform(0.8, 1.4, count)
    return [
        SphereObstacle(name=f"o{i}", center=(r * d).tolist(), radius=0.02)
        for i, (d, r) in enumerate(zip(directions, radii, strict=True))
    ]


def growth_table(kinematics, spheres, states, counts, repeats) -> list[str]:
    header = (
        "| obstacles | end-effector C_o (µs) | observer whole-arm query (µs) | "
        "hjb_avoid law (µs) |"
    )
    lines = [header, "|---|---|---|---|"]
    for count in counts:
        cost, arm, law = growth_row(kinematics, spheres, states, count, repeats)
        lines.append(f"| {count} | {cost:.0f} | {arm:.0f} | {law:.0f} |")
    return lines


def growth_row(kinematics, spheres, states, count, repeats) -> tuple[float, ...]:
    """Median µs, with `count` obstacles, of the paper's C_o, the observer's
    whole-arm SceneGraph query and the hjb_avoid law."""
    Q, R = resolve_gains("default")
    config = AvoidanceConfig()
    obstacles = obstacle_field(count)
    centers = np.array([o.center for o in obstacles])
    points = [kinematics.pose(q)[:3] for q, _ in states]
    cost = time_each(
        lambda p: laws.collision_cost(p, centers, 5.0, 50.0), points, repeats
    )

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    add_ur10_model(plant)
    plant.Finalize()
    geometry = add_obstacle_geometry(builder, scene_graph, obstacles)
    observer = builder.AddSystem(
        CollisionCostObserver(
            ArmKinematics(plant),
            obstacles,
            obstacle_geometry_ids=geometry.geometry_ids,
            arm_geometry_ids=arm_geometry_ids(plant, scene_graph),
        )
    )
    builder.Connect(
        plant.get_state_output_port(), observer.GetInputPort("estimated_state")
    )
    builder.Connect(
        scene_graph.get_query_output_port(), observer.GetInputPort("query_object")
    )
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    observer_context = observer.GetMyContextFromRoot(context)
    port = observer.GetOutputPort("arm_clearance")

    def query(q):
        plant.SetPositions(plant_context, q)
        port.Eval(observer_context)

    arm = time_each(query, [q for q, _ in states[: max(2, len(states) // 10)]], 1)

    # (Packed once, as the controller does at construction: the column
    # times the law, not the packing.)
    packed = pack_obstacles(obstacles)

    def avoid(item):
        q, X_r = item
        X, J = kinematics.pose_and_jacobian(q)
        # (The spheres as the controller takes them: the compiled chain.)
        at = spheres.at(q, compiled=True)
        hjb_avoid_velocity(
            J,
            pose_error(X, X_r),
            Q,
            R,
            q=q,
            spheres=at,
            obstacles=packed,
            position_limits=kinematics.position_limits(),
            config=config,
            period=PERIOD,
        )

    law = time_each(avoid, states[: max(2, len(states) // 5)], 1)
    return percentiles(cost)[0], percentiles(arm)[0], percentiles(law)[0]


def throughput_table(episodes: int) -> list[str]:
    # Table I's task set, drawn from its seed (the same as docs/results/tasks.json).
    kinematics = ArmKinematics(make_kinematics_plant())
    task_set = generate_task_set(kinematics, make_arm_spheres(), SamplingConfig())
    protocol = Protocol(num_trials=1)
    methods = [make_method("hjb")]
    jobs = make_jobs(methods, task_set, protocol, ["regulation"], max_tasks=episodes)
    lines = [
        "| workers | episodes | wall (s) | episodes / s | speed-up |",
        "|---|---|---|---|---|",
    ]
    base = None
    for workers in (1, 2):
        start = time.perf_counter()
        run_jobs(methods, task_set, protocol, jobs, workers=workers, progress=False)
        wall = time.perf_counter() - start
        rate = len(jobs) / wall
        base = base or rate
        lines.append(
            f"| {workers} | {len(jobs)} | {wall:.1f} | {rate:.2f} | {rate / base:.2f}× |"
        )
    return lines


def _resident_megabytes() -> float:
    # (Linux's current resident size; elsewhere the peak, which a growth
    # shows as well.)
    try:
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        import resource

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak / (2**20 if sys.platform == "darwin" else 2**10)


def _diagrams_alive() -> int:
    gc.collect()
    return sum(type(o).__name__ == "Diagram" for o in gc.get_objects())


def memory_table(warmup: int, episodes: int) -> list[str]:
    """What one process keeps of each benchmark episode: its resident memory
    after `warmup` episodes (which fill the module caches and the
    allocator's arenas) and after `episodes` more, and the diagrams left
    alive by those."""
    kinematics = ArmKinematics(make_kinematics_plant())
    task_set = generate_task_set(kinematics, make_arm_spheres(), SamplingConfig())
    protocol = Protocol(num_trials=1)
    lines = [
        (
            f"| method | case | resident after {warmup} episodes (MB) "
            f"| after {warmup} + {episodes} (MB) | kept / episode (MB) "
            f"| diagrams left alive by the {episodes} |"
        ),
        "|---|---|---|---|---|---|",
    ]
    for name, case in (("hjb", "regulation"), ("hjb_reach", "regulation_obstacle")):
        context = JobContext([make_method(name)], task_set, protocol)
        count = len(task_set.case(case))
        jobs = [Job(0, case, i % count, 0) for i in range(warmup + episodes)]
        for job in jobs[:warmup]:
            run_job(context, job)
        diagrams, resident = _diagrams_alive(), _resident_megabytes()
        for job in jobs[warmup:]:
            run_job(context, job)
        after = _resident_megabytes()
        left = _diagrams_alive() - diagrams
        lines.append(
            f"| {name} | {case} | {resident:.0f} | {after:.0f} "
            f"| {(after - resident) / episodes:.2f} | {left} |"
        )
    note = (
        "Longer loops of every path a user drives from Python, on both ends "
        "of the supported Drake range: [results/memory.md](results/memory.md) "
        "(`python benchmarks/memory.py`)."
    )
    lines += ["", note]
    return lines


def profile_lines(top: int = 12) -> list[str]:
    scenario = load_scenario(EPISODE_SCENARIOS, "regulation")
    scenario.plant.mode = "kinematic"
    scenario.duration = 5.0
    profiler = cProfile.Profile()
    profiler.enable()
    run_scenario(scenario)
    profiler.disable()
    stream = io.StringIO()
    stats = pstats.Stats(profiler, stream=stream)
    stats.sort_stats("tottime").print_stats(top)
    table = [
        line
        for line in stream.getvalue().splitlines()
        if line.strip() and not line.startswith(("   Ordered", "   List"))
    ]
    return ["```", *table[-(top + 1) :], "```"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer samples")
    parser.add_argument(
        "--output",
        type=Path,
        default=OUTPUTS / "performance.md",
        help="default: outputs/performance.md (the committed page: "
        "docs/performance.md)",
    )
    args = parser.parse_args(argv)
    started = time.perf_counter()
    kinematics = ArmKinematics(make_kinematics_plant())
    spheres = make_arm_spheres()
    states = sample_states(kinematics, 20 if args.quick else 200)
    repeats = 2 if args.quick else 5
    sections = [
        ("One control step", step_table(kinematics, spheres, states, repeats)),
        (
            "Simulation speed, against the minimal pydrake loop",
            loop_table(2.0 if args.quick else 10.0, 2 if args.quick else 5),
        ),
        (
            "Growth with the number of obstacles",
            growth_table(
                kinematics,
                spheres,
                states,
                (1, 10, 100) if args.quick else (1, 10, 100, 1000),
                repeats,
            ),
        ),
        ("Benchmark throughput", throughput_table(4 if args.quick else 16)),
        (
            "Memory: what a process keeps of each episode",
            memory_table(*((2, 3) if args.quick else (10, 40))),
        ),
        (
            "Where Table I's time goes",
            time_share_lines(2 if args.quick else 10),
        ),
        (
            "Where one regulation episode's time goes (cProfile, top functions)",
            profile_lines(),
        ),
    ]
    elapsed = time.perf_counter() - started
    command = "python benchmarks/performance.py" + (" --quick" if args.quick else "")
    intro = (
        f"Generated by `{command}` in {elapsed / 60:.1f} min on this machine "
        f"({os.cpu_count()} cores; {len(states)} sampled states, {repeats} rounds). "
        "Figures of one table come from one run: read them as ratios."
    )
    lines = ["# Performance", "", provenance_line(), "", intro]
    for title, body in sections:
        lines += ["", f"## {title}", "", *body]
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
