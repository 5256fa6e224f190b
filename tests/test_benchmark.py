"""The Table I protocol: task sets, episodes, calibration and the report."""

import dataclasses
import functools
import json

import numpy as np
import pytest

from hjb_drake.benchmark.calibration import calibrate_gain, median_convergence_time
from hjb_drake.benchmark.episodes import Method, Protocol, run_episode
from hjb_drake.benchmark.report import (
    EPISODES_FILE,
    load_summaries,
    write_episodes_csv,
    write_report,
)
from hjb_drake.benchmark.tasks import SamplingConfig, TaskSet, generate_task_set
from hjb_drake.control.configs import HjbConfig, HjbReachConfig
from hjb_drake.task_space import pose_error

SMALL = SamplingConfig(seed=11, num_targets=3, num_starts=2, num_circles=4)


@pytest.fixture(scope="module")
def task_set(kinematics, spheres):
    return generate_task_set(kinematics, spheres, SMALL)


def test_task_set_is_reproducible_and_round_trips(
    kinematics, spheres, task_set, tmp_path
):
    again = generate_task_set(kinematics, spheres, SMALL)
    assert dataclasses.asdict(again) == dataclasses.asdict(task_set)
    loaded = TaskSet.load(task_set.save(tmp_path / "tasks.json"))
    assert dataclasses.asdict(loaded) == dataclasses.asdict(task_set)
    other = generate_task_set(kinematics, spheres, dataclasses.replace(SMALL, seed=12))
    assert other.regulation[0].target_pose != task_set.regulation[0].target_pose


def test_regulation_tasks_respect_the_sampling_rules(kinematics, spheres, task_set):
    assert len(task_set.regulation) == SMALL.num_targets * SMALL.num_starts
    lower, upper = kinematics.position_limits()
    for plain, obstacle in zip(
        task_set.regulation, task_set.regulation_obstacle, strict=True
    ):
        q = np.asarray(plain.start_q)
        assert np.all(q >= lower) and np.all(q <= upper)
        sigma = np.linalg.svd(kinematics.jacobian(q), compute_uv=False)[-1]
        assert sigma >= SMALL.min_singular_value
        p_start = kinematics.pose(q)[:3]
        p_target = np.asarray(plain.target_pose[:3])
        assert np.linalg.norm(p_start - p_target) >= SMALL.min_distance
        # The obstacle sits midway and clears the arm at the start.
        assert np.allclose(obstacle.obstacle_center, 0.5 * (p_start + p_target))
        clearance = spheres.clearances(
            q, [obstacle.obstacle_center], [obstacle.obstacle_radius]
        )
        assert clearance.min() >= 0.02
        assert not plain.obstacle_center


def test_circles_are_reachable_all_around(kinematics, task_set):
    circles = task_set.tracking_slow + task_set.tracking_fast
    assert len(circles) == SMALL.num_circles
    assert all(c.angular_speed < 1.0 for c in task_set.tracking_slow)
    assert all(c.angular_speed > 1.0 for c in task_set.tracking_fast)
    for circle in circles:
        # The start is the centre, at the circle's orientation.
        X = kinematics.pose(circle.start_q)
        target = np.concatenate([circle.center, circle.quaternion_wxyz])
        assert np.linalg.norm(pose_error(X, target)) < 1e-9


def test_episodes_are_deterministic_and_trials_differ(task_set):
    method = Method("hjb", HjbConfig())
    protocol = Protocol(regulation_duration=3.0, num_trials=2)
    task = task_set.regulation[0]
    first = run_episode(method, "regulation", task, 0, 0, protocol)
    again = run_episode(method, "regulation", task, 0, 0, protocol)
    other = run_episode(method, "regulation", task, 0, 1, protocol)
    wall_clock = {"mean_compute_time", "first_compute_time"}
    for key, value in dataclasses.asdict(first).items():
        if key not in wall_clock:
            np.testing.assert_equal(value, getattr(again, key), err_msg=key)
    assert first.antc != other.antc


def test_calibration_of_a_method_that_does_not_respond(task_set):
    # The HJB law's speed at 125 Hz is bounded by its sampled-data guard and
    # the velocity limits, not by Q: the calibration notices and stops.
    method = Method("hjb", HjbConfig())
    protocol = Protocol(regulation_duration=6.0)
    result = calibrate_gain(method, task_set.regulation[:2], protocol, target_time=0.5)
    assert len(result.history) <= 4
    assert result.relative_error > 0.1


def test_report_has_every_row(task_set, tmp_path):
    method = Method("hjb", HjbConfig())
    protocol = Protocol(regulation_duration=3.0, tracking_duration=2.0, num_trials=2)
    summaries = [
        run_episode(method, case, task_set.case(case)[0], 0, trial, protocol)
        for case in [
            "regulation",
            "regulation_obstacle",
            "tracking_slow",
            "tracking_fast",
        ]
        for trial in range(2)
    ]
    paths = write_report(summaries, ["hjb"], [], tmp_path, title="t", notes=[])
    text = paths["md"].read_text()
    assert "| hjb |" in text and "225 ± 1.5" in text
    rows = paths["csv"].read_text().splitlines()
    assert len(rows) == 1 + 4
    assert paths["png"].read_bytes()[:4] == b"\x89PNG"


def test_calibration_reaches_the_target_time(task_set):
    from hjb_drake.benchmark.methods import make_method

    protocol = Protocol(regulation_duration=8.0)
    tasks = task_set.regulation[:3]
    method = make_method("svf_clik")
    at_one, _ = median_convergence_time(method, tasks, protocol)
    target = 0.7 * at_one
    result = calibrate_gain(method, tasks, protocol, target_time=target)
    assert result.relative_error <= 0.10
    # Faster needs a larger gain.
    assert result.gain > 1.0
    again, _ = median_convergence_time(method.with_gain(result.gain), tasks, protocol)
    assert abs(again - target) <= 0.10 * target


@pytest.mark.slow
def test_smoke_benchmark_has_every_row_with_finite_numbers(tmp_path):
    import csv

    from hjb_drake.benchmark.drivers import table1
    from hjb_drake.benchmark.methods import METHOD_NAMES

    code = table1.main(
        ["--smoke", "--max-tasks", "1", "--trials", "2", "--output-dir", str(tmp_path)]
    )
    assert code == 0
    rows = list(csv.DictReader((tmp_path / "table1.csv").open()))
    assert {(r["method"], r["case"]) for r in rows} == {
        (m, c)
        for m in METHOD_NAMES
        for c in ["regulation", "regulation_obstacle", "tracking_slow", "tracking_fast"]
    }
    for row in rows:
        assert np.isfinite(float(row["antc_mean"])), row
        assert np.isfinite(float(row["antc_std"])), row
        assert np.isfinite(float(row["mean_compute_time_us"])), row
    table = (tmp_path / "table1.md").read_text()
    for method in METHOD_NAMES:
        assert f"| {method} |" in table
    assert (tmp_path / "table1.png").exists() and (
        tmp_path / "calibration.json"
    ).exists()
    episodes = load_summaries(tmp_path / EPISODES_FILE)
    assert len(episodes) == sum(int(r["episodes"]) for r in rows)
    # Re-written from what it holds, the gzipped table has the same bytes.
    again = tmp_path / "again" / EPISODES_FILE
    again.parent.mkdir()
    write_episodes_csv(episodes, again)
    assert again.read_bytes() == (tmp_path / EPISODES_FILE).read_bytes()


def _run_to_checkpoint(methods, task_set, protocol, jobs, checkpoint):
    """`jobs` in this process, every finished one appended to `checkpoint`."""
    from hjb_drake.benchmark.runner import run_jobs

    return run_jobs(
        methods,
        task_set,
        protocol,
        jobs,
        workers=1,
        progress=False,
        checkpoint=checkpoint,
    )


def test_an_interrupted_run_resumes_from_its_checkpoint(task_set, tmp_path):
    from hjb_drake.benchmark.runner import load_checkpoint, make_jobs

    protocol = Protocol(num_trials=2, regulation_duration=1.0, tracking_duration=0.5)
    methods = [Method("hjb", HjbConfig())]
    jobs = make_jobs(methods, task_set, protocol, ["regulation"], max_tasks=2)
    # Trial by trial: an interrupted run leaves whole trials behind it.
    assert [job.trial for job in jobs] == [0, 0, 1, 1]
    checkpoint = tmp_path / "episodes.partial.jsonl"
    first = _run_to_checkpoint(methods, task_set, protocol, jobs[:2], checkpoint)
    assert len(load_checkpoint(checkpoint)) == 2
    # (A last line cut short by a kill is ignored, not an error.)
    # Mark the stored episodes so a rerun can be told from a read.
    records = [json.loads(line) for line in checkpoint.read_text().splitlines()[:2]]
    for record in records:
        record["summary"]["antc"] = -1.0
    marked = [json.dumps(record) for record in records] + ['{"key": "hjb/regul']
    checkpoint.write_text("\n".join(marked) + "\n")
    resumed = _run_to_checkpoint(methods, task_set, protocol, jobs, checkpoint)
    assert [s.antc for s in resumed[:2]] == [-1.0, -1.0]
    assert all(s.antc > 0.0 for s in resumed[2:])
    assert [s.trial for s in resumed] == [0, 0, 1, 1]
    assert len(load_checkpoint(checkpoint)) == 4
    assert first[0].task_id == resumed[0].task_id


def test_recycled_worker_processes_give_the_same_episodes(task_set, monkeypatch):
    from helpers import comparable

    from hjb_drake.benchmark import runner

    pools = []

    class CountedPool(runner.ProcessPoolExecutor):
        def __init__(self, *args, **kwargs):
            pools.append(kwargs["max_workers"])
            super().__init__(*args, **kwargs)

    protocol = Protocol(num_trials=1, regulation_duration=0.5)
    methods = [Method("hjb", HjbConfig()), Method("hjb_reach", HjbReachConfig())]
    jobs = runner.make_jobs(methods, task_set, protocol, ["regulation"], max_tasks=3)
    run = functools.partial(
        runner.run_jobs, methods, task_set, protocol, jobs, progress=False
    )
    alone = run(workers=1)
    monkeypatch.setattr(runner, "ProcessPoolExecutor", CountedPool)
    recycled = run(workers=2, episodes_per_process=2)
    # 6 jobs, 2 processes of 2 episodes a pool: 2 pools, the second fresh.
    assert pools == [2, 2]
    assert [comparable(s) for s in recycled] == [comparable(s) for s in alone]
    # One worker, more jobs than its share: pools of one process, not this
    # process.
    pools.clear()
    one = run(workers=1, episodes_per_process=4)
    assert pools == [1, 1]
    assert [comparable(s) for s in one] == [comparable(s) for s in alone]
    with pytest.raises(ValueError, match="episodes_per_process: must be a whole"):
        run(workers=2, episodes_per_process=0)


def test_forgetting_a_method_reruns_only_its_episodes(task_set, tmp_path):
    from hjb_drake.benchmark.runner import (
        forget_methods,
        load_checkpoint,
        make_jobs,
    )

    protocol = Protocol(num_trials=1, regulation_duration=0.5)
    methods = [Method("hjb", HjbConfig()), Method("hjb_reach", HjbReachConfig())]
    jobs = make_jobs(methods, task_set, protocol, ["regulation"], max_tasks=1)
    checkpoint = tmp_path / "episodes.partial.jsonl"
    _run_to_checkpoint(methods, task_set, protocol, jobs, checkpoint)
    with checkpoint.open("a") as f:
        f.write('{"key": "hjb_reach/regul')  # a kill while writing
    forget_methods(checkpoint, ["hjb"])
    assert [key.split("/")[0] for key in load_checkpoint(checkpoint)] == ["hjb_reach"]
    assert checkpoint.read_text().count("\n") == 1


_RERUN_CASES = [
    (["--rerun", "hjb_reach"], "--rerun needs --resume"),
    (["--resume", "--rerun", "hjb_rech"], "--rerun: hjb_rech not among --methods"),
]


@pytest.mark.parametrize(
    "driver, flags, message",
    [
        *[
            (driver, *case)
            for driver in ("table1", "avoidance")
            for case in _RERUN_CASES
        ],
        (
            "table1",
            ["--methods", "hjb,hjbb"],
            "--methods: unknown hjbb (known: hjb_reach, hjb, hjb_avoid, rrt_kdl",
        ),
        ("table1", ["--methods", ","], "--methods: none given"),
        ("avoidance", ["--cases", "regulation,nope"], "--cases: unknown nope"),
        (
            "avoidance",
            ["--methods", "hjb (paper law),hjbb"],
            (
                "--methods: unknown hjbb (known: hjb (paper law), hjb_avoid, "
                "hjb_avoid (bare), hjb_reach, drake_diffik, drake_diffik_collision, "
                "hjb,"
            ),
        ),
    ],
)
def test_a_bad_rerun_or_name_is_one_line_and_writes_nothing(
    tmp_path, capsys, driver, flags, message
):
    import importlib

    main = importlib.import_module(f"hjb_drake.benchmark.drivers.{driver}").main
    output = tmp_path / "out"
    smoke = ["--smoke"] if driver == "table1" else ["--max-tasks", "1"]
    assert main([*smoke, "--output-dir", str(output), *flags]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: ")
    assert message in err and not output.exists()


@pytest.mark.parametrize(
    "driver, flags, message",
    [
        # A traceback after the calibration before (numpy's seeding, an
        # empty report), or a run of nothing:
        ("table1", ["--trials", "-1"], "--trials: must be a whole number >= 1, got -1"),
        ("table1", ["--seed", "-1"], "--seed: must be a whole number >= 0, got -1"),
        ("table1", ["--max-tasks", "0"], "--max-tasks: must be a whole number >= 1"),
        ("table1", ["--time-budget", "-5"], "--time-budget: must be a positive number"),
        (
            "table1",
            ["--target-time", "nan"],
            "--target-time: must be a positive number",
        ),
        ("avoidance", ["--workers", "0"], "--workers: must be a whole number >= 1"),
        ("conveyor", ["--items", "0"], "--items: must be a whole number >= 1, got 0"),
        ("faults", ["--duration", "inf"], "--duration: must be a positive number"),
        ("reproduce", ["--workers", "-2"], "--workers: must be a whole number >= 1"),
        ("scaling", ["--tasks", "x"], "--tasks: must be a whole number >= 1, got 'x'"),
    ],
)
def test_a_bad_count_or_time_stops_the_program_before_it_starts(
    tmp_path, capsys, monkeypatch, driver, flags, message
):
    import importlib

    monkeypatch.chdir(tmp_path)
    main = importlib.import_module(f"hjb_drake.benchmark.drivers.{driver}").main
    with pytest.raises(SystemExit) as stop:
        main(flags)
    assert stop.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert message in last and "error: argument" in last
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--following-error-limit", "0.05"], "the protective stop is the command"),
        (["--following-error-limit", "-1"], "must be a positive number, got -1"),
        (["--following-error-limit", "nan"], "must be a positive number, got nan"),
    ],
)
def test_a_protective_stop_without_the_stage_is_one_line_and_writes_nothing(
    tmp_path, capsys, flags, message
):
    from hjb_drake.benchmark.drivers.table1 import main

    output = tmp_path / "out"
    assert main(["--smoke", "--output-dir", str(output), *flags]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: ")
    assert message in err and not output.exists()


def test_calibration_file_round_trips_and_names_a_missing_method(tmp_path):
    from hjb_drake.benchmark.calibration import CalibrationResult, load_calibration

    results = [
        CalibrationResult("hjb", 1.0, 4.2, 4.25, 0.9, [(1.0, 4.2)]),
        CalibrationResult("adp", 2.5, 4.3, 4.25, 0.8, [(1.0, 9.0), (2.5, 4.3)]),
    ]
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps([dataclasses.asdict(r) for r in results]))
    assert load_calibration(path, ["adp", "hjb"]) == results[::-1]
    with pytest.raises(ValueError, match=r"calibration\.json: no calibration for rnn"):
        load_calibration(path, ["hjb", "rnn"])


def test_obstacle_variants_fit_in_the_midway_sphere_or_cross_the_midpoint(task_set):
    from hjb_drake.benchmark.episodes import midway_obstacle
    from hjb_drake.geometry import obstacles
    from hjb_drake.sim.configs import BoxObstacle, CylinderObstacle

    protocol = Protocol()
    task = task_set.regulation_obstacle[0]
    center = np.asarray(task.obstacle_center)
    r = task.obstacle_radius
    box = midway_obstacle("regulation_obstacle_box", task, protocol)
    assert isinstance(box, BoxObstacle)
    # The cube's corners lie on the sphere: start and goal keep their clearance.
    assert np.linalg.norm(np.asarray(box.size) / 2) == pytest.approx(r)
    cylinder = midway_obstacle("regulation_obstacle_cylinder", task, protocol)
    assert isinstance(cylinder, CylinderObstacle)
    assert np.hypot(cylinder.radius, cylinder.length / 2) == pytest.approx(r)
    moving = midway_obstacle("regulation_obstacle_moving", task, protocol)
    assert obstacles.center(moving, protocol.crossing_time) == pytest.approx(center)
    start = np.asarray(task.target_pose[:3]) - 2 * (
        np.asarray(task.target_pose[:3]) - center
    )
    v = np.asarray(moving.velocity)
    assert np.linalg.norm(v) == pytest.approx(protocol.crossing_speed)
    assert abs(v @ (center - start)) < 1e-9 and abs(v[2]) < 1e-12
    assert task_set.case("regulation_obstacle_box") is task_set.regulation_obstacle
    with pytest.raises(ValueError, match="unknown case"):
        task_set.case("regulation_obstacles")


def test_moving_obstacles_start_clear_and_miss_the_base(spheres):
    """On the benchmark's 125 midway-obstacle tasks, the crossing sphere
    starts at least 2 cm from the arm and never comes within 2 cm of the
    spheres nothing can move (base, shoulder axis): without the side rule 8
    started within 2 cm (6 inside the arm) and 1 went through the base."""
    from pathlib import Path

    from hjb_drake.benchmark.episodes import midway_obstacle
    from hjb_drake.geometry import obstacles

    protocol = Protocol()
    tasks = TaskSet.load(
        Path(__file__).resolve().parents[1] / "docs" / "results" / "tasks.json"
    ).regulation_obstacle
    times = np.arange(0.0, protocol.regulation_duration + 1e-9, 0.05)
    for task in tasks:
        moving = midway_obstacle("regulation_obstacle_moving", task, protocol)
        q = np.asarray(task.start_q)
        at = spheres.at(q)
        fixed = np.linalg.norm(at.jacobians, axis=(1, 2)) < 0.05
        assert fixed.sum() >= 2  # the base's spheres at least
        start = spheres.clearances(q, [obstacles.center(moving, 0.0)], [moving.radius])
        assert np.min(start) >= protocol.crossing_start_clearance, task.task_id
        path = np.array([obstacles.center(moving, t) for t in times])
        gaps = (
            np.linalg.norm(at.centers[fixed][:, None, :] - path[None], axis=2)
            - at.radii[fixed][:, None]
            - moving.radius
        )
        assert np.min(gaps) >= protocol.crossing_start_clearance, task.task_id


def test_the_minimal_loop_yardstick_regulates_like_ours():
    # The yardstick performance.py times ours against must do the same job:
    # from the regulation start, it reaches the target pose.
    import numpy as np
    from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

    from hjb_drake.apps.episode.preflight import run_preflight
    from hjb_drake.apps.episode.scenario import load_scenario
    from hjb_drake.apps.episode.targets import target_path
    from hjb_drake.benchmark.minimal_loop import build_minimal_loop
    from hjb_drake.control.gains import resolve_gains
    from hjb_drake.model.arm import make_kinematics_plant
    from hjb_drake.model.kinematics import ArmKinematics
    from hjb_drake.task_space import pose_error, rigid_transform_from_pose

    scenario = load_scenario("scenarios.yaml", "regulation")
    q0 = run_preflight(scenario).q0
    X_r = target_path(scenario.target).pose()
    Q, R = resolve_gains("default")
    diagram, set_start = build_minimal_loop(
        "kinematic", rigid_transform_from_pose(X_r), Q, R, 0.008
    )
    simulator = Simulator(diagram)
    ResetIntegratorFromFlags(simulator, "explicit_euler", 0.008)
    context = simulator.get_mutable_context()
    set_start(context, q0)
    simulator.AdvanceTo(5.0)
    q = context.get_continuous_state_vector().CopyToVector()
    kinematics = ArmKinematics(make_kinematics_plant())
    e = pose_error(kinematics.pose(q), X_r)
    assert np.linalg.norm(e) < 2e-3


def test_the_bounds_line_counts_only_the_episodes_that_record_them():
    from hjb_drake.benchmark.episodes import EpisodeSummary
    from hjb_drake.benchmark.report import bounds_note

    def episode(method, step, excess, following=0.002):
        return EpisodeSummary(
            method,
            "regulation",
            "t00s0",
            0,
            True,
            1.0,
            1.0,
            np.inf,
            False,
            False,
            1.0,
            1.0,
            1.0,
            1e-4,
            np.nan,
            step,
            excess,
            following,
        )

    summaries = [
        episode("hjb_reach", 1.0, 0.0),
        episode("hjb_reach", 0.5, 0.002),
        episode("hjb", np.nan, np.nan, np.nan),
        # A contact pushed the arm 1.5 rad off its commands, and a joint
        # 7.5 µrad past its limit: counted apart.
        episode("rnn", 1.0, 7.5e-6, 1.5),
        episode("rnn", 1.0, 0.0, 0.3),
        episode("rnn", 1.0, 0.0),
    ]
    methods = ["hjb_reach", "hjb", "rnn", "adp"]
    note = bounds_note(summaries, methods, "dynamic")
    # The kinematic plant has no contacts: there the arm held a joint at
    # its limit while the commands drove it on.
    kinematic = bounds_note(summaries, methods, "kinematic")
    assert "A contact held or pushed the arm" in note
    assert "contact" not in kinematic
    assert "The ideal arm held a joint at its position limit" in kinematic
    assert kinematic.split(" (following error")[1] == note.split(" (following error")[1]
    assert "over the 5 episodes that record them" in note
    assert "hjb_reach 1 / 2 mrad" in note and "rnn 1 / 0 mrad" in note
    assert (
        "rnn 2 episodes (1 outside a limit, by up to 0.0075 mrad; following "
        "error up to 1.5 rad)" in note
    )
    assert "hjb_reach 2 episodes" not in note
    assert "Not recorded for hjb (" in note and "adp" not in note


def test_the_time_shares_time_each_baselines_own_algorithm(task_set):
    from hjb_drake.benchmark.methods import make_method
    from hjb_drake.benchmark.runner import make_jobs
    from hjb_drake.benchmark.time_shares import ALGORITHMS, time_jobs

    protocol = Protocol(num_trials=1, regulation_duration=0.3)
    methods = [make_method(name) for name, *_ in ALGORITHMS]
    jobs = make_jobs(methods, task_set, protocol, ["regulation_obstacle"], max_tasks=1)
    before = [getattr(owner, name) for _, _, owner, name in ALGORITHMS]
    wall, algorithm = time_jobs(methods, task_set, protocol, jobs)
    # Every algorithm is where its controller looks it up: each was timed,
    # inside its method's episodes.
    assert all(0.0 < algorithm[name] < wall[name] for name in algorithm), algorithm
    # And every one is put back.
    assert [getattr(owner, name) for _, _, owner, name in ALGORITHMS] == before
