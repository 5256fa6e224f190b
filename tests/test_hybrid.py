"""The hybrid reach controller (hjb_reach + a global planner when it
stalls), the arm's self-contact, and the clutter task generator."""

import dataclasses
import warnings

import numpy as np
import pytest

from hjb_drake.apps.episode.preflight import Preflight
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.benchmark.clutter_tasks import (
    ClutterSampling,
    ClutterTask,
    sample_clutter_tasks,
    task_scenario,
)
from hjb_drake.control.configs import HjbReachConfig
from hjb_drake.control.hybrid import GlobalPlannerConfig, ValidityCheck
from hjb_drake.geometry.arm_spheres import make_arm_spheres
from hjb_drake.geometry.obstacles import law_obstacle
from hjb_drake.geometry.self_contact import self_contact_checker
from hjb_drake.geometry.shapes import pack_obstacles
from hjb_drake.loading import ScenarioError
from hjb_drake.model.arm import make_arm_model
from hjb_drake.sim.configs import (
    BoxObstacle,
    CylinderObstacle,
    ObstacleWaypoint,
    SphereObstacle,
)

# A task on which hjb_reach alone stalls among 5 obstacles of
# 3 shapes and does not converge (the clutter generator's reporting
# seed 12, task clutter01: "stalled first at t = 2.34 s ... after 4 branch
# switch(es)", RMS error 0.95 at 10 s); the hybrid plans once and reaches.
STALLING_TASK = ClutterTask(
    task_id="clutter01",
    kind="clutter",
    start_q=[-2.4273930358824938, -2.8249255099236175, 0.8280307492140815, 1.3324892276805347, -1.0465904636260541, 0.04577740353606119],
    goal_q=[-0.235208496624022, -2.278176120749386, 0.626184892135643, 2.953821733145353, 2.076316044295731, -0.06902229460470988],
    target_pose=[0.4917155327724128, -0.24050639441969338, 1.054362623514275, 0.12293890544681144, -0.5942110982621243, 0.7540863598029302, 0.2513025232440496],
    obstacles=[
        {"shape": "cylinder", "center": [0.19573323088346237, 0.09262787429456504, 1.229213116856037], "radius": 0.05110220552823139, "length": 0.1548477065922919, "rpy_deg": [-129.63054719751577, -63.85863247455066, -47.93335867402362]},
        {"shape": "cylinder", "center": [-0.46948805077317896, -0.0871269478436831, 0.8907176760633434], "radius": 0.05108066374540425, "length": 0.23307106489176196, "rpy_deg": [-127.07026655641722, 31.99781336378524, -148.81223589846175]},
        {"shape": "box", "center": [-0.21890424455128477, 0.16756682484371266, 1.0866034917831628], "size": [0.11863296906571154, 0.14085366381053874, 0.09958295055402441], "rpy_deg": [102.30650514643906, 53.61042962879014, -69.83331653654523]},
        {"shape": "sphere", "center": [-0.2389525801057003, 0.09022631164745987, 0.6882108256054502], "radius": 0.10996320360256205},
        {"shape": "box", "center": [-0.47713097237341956, -0.03637471652808416, 1.1325524785681533], "size": [0.1299066080755003, 0.10647333968693551, 0.16378518825474642], "rpy_deg": [-177.35181077685573, 35.3160813444955, 25.877728616376288]},
    ],
)  # fmt: skip


def _run(task, controller, duration=10.0, obstacles=None):
    scenario = task_scenario(task, controller, duration=duration)
    if obstacles is not None:
        scenario.obstacles = obstacles
    preflight = Preflight(
        q0=np.asarray(task.start_q), start_ik=None, target_ik=None, reachable=True
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_scenario(scenario, preflight=preflight, stop_when_settled=0.5)


def test_hybrid_equals_the_law_where_the_law_does_not_stall():
    # The stalling task's start and goal with one sphere far off the way:
    # hjb_reach converges without a stall, so the hybrid never plans and
    # its episode is the law's.
    far = [SphereObstacle(name="far", center=[1.0, 1.0, 1.5], radius=0.05)]
    law = _run(STALLING_TASK, HjbReachConfig(), obstacles=far)
    hybrid = _run(
        STALLING_TASK, HjbReachConfig(planner=GlobalPlannerConfig()), obstacles=far
    )
    assert law.converged
    assert "stalled" not in law.controller_status
    assert "planner: 0 call(s)" in hybrid.controller_status
    assert law.q.shape == hybrid.q.shape
    np.testing.assert_allclose(hybrid.q, law.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(hybrid.u, law.u, rtol=0, atol=1e-9)
    assert hybrid.antc == pytest.approx(law.antc, abs=1e-9)


def test_hybrid_plans_where_the_law_stalls_and_reaches():
    law = _run(STALLING_TASK, HjbReachConfig())
    assert not law.converged and "stalled first" in law.controller_status
    hybrid = _run(STALLING_TASK, HjbReachConfig(planner=GlobalPlannerConfig()))
    status = hybrid.controller_status
    assert "planner: " in status and "0 call(s)" not in status, status
    assert "stall: found" in status, status
    assert hybrid.converged, status
    assert not hybrid.collided
    assert hybrid.min_clearance > 0.0
    # The arm never touches itself (Drake's geometry, every 3rd step).
    assert self_contact_checker().path_clearance(hybrid.q[::3]) > 0.0


def test_planner_failure_falls_back_to_the_law_and_says_so():
    # A budget of one validity check finds nothing: the law alone (its
    # branch switches), and the status says so.
    planner = GlobalPlannerConfig(max_checks=1, max_calls=1)
    hybrid = _run(STALLING_TASK, HjbReachConfig(planner=planner), duration=3.0)
    status = hybrid.controller_status
    assert "planner: 1 call(s), 0 path(s) found" in status, status
    assert "the law alone" in status
    assert "branch switch" in status


@pytest.fixture(scope="module")
def arm():
    return make_arm_model(), make_arm_spheres()


def _check(arm, obstacles, q_start, t=0.0, self_pairs=None):
    model, spheres = arm
    lower, upper = model.kinematics().position_limits()
    return ValidityCheck(
        spheres,
        pack_obstacles([law_obstacle(o) for o in obstacles]),
        lower,
        upper,
        t=t,
        margin=0.02,
        q_start=q_start,
        self_pairs=self_pairs,
    )


Q_CLEAR = np.array([0.0, -1.2, 1.4, -1.0, 1.2, 0.2])
Q_OTHER = np.array([1.5, -1.2, 1.4, -1.0, 1.2, 0.2])


@pytest.mark.parametrize("kind", ["sphere", "box", "cylinder", "moving", "scripted"])
def test_validity_check_takes_every_obstacle_kind(arm, kind):
    _model, spheres = arm
    # An obstacle on the wrist at Q_OTHER, of each kind (the moving one
    # gets there at t = 1 s from 1 m away).
    p = spheres.centers(Q_OTHER)[-3]
    obstacle = {
        "sphere": SphereObstacle(center=p.tolist(), radius=0.05),
        "box": BoxObstacle(center=p.tolist(), size=[0.1, 0.1, 0.1]),
        "cylinder": CylinderObstacle(center=p.tolist(), radius=0.05, length=0.1),
        "moving": SphereObstacle(
            center=(p - [1.0, 0.0, 0.0]).tolist(), radius=0.05, velocity=[1, 0, 0]
        ),
        # On timed waypoints: 1 m above at t = 0, on the wrist at t = 1 s.
        "scripted": SphereObstacle(
            radius=0.05,
            waypoints=[
                ObstacleWaypoint(time=0.0, offset=(p + [0.0, 0.0, 1.0]).tolist()),
                ObstacleWaypoint(time=1.0, offset=p.tolist()),
                ObstacleWaypoint(time=2.0, offset=(p + [1.0, 0.0, 0.0]).tolist()),
            ],
            interpolation="cubic",
        ),
    }[kind]
    t = 1.0 if kind in ("moving", "scripted") else 0.0
    check = _check(arm, [obstacle], Q_CLEAR, t=t)
    assert check(Q_CLEAR)
    assert not check(Q_OTHER)
    if kind in ("moving", "scripted"):
        # At t = 0 the sphere is 1 m away: the same configuration is valid.
        assert _check(arm, [obstacle], Q_CLEAR, t=0.0)(Q_OTHER)


def test_validity_check_takes_the_arm_itself(arm):
    _, spheres = arm
    folded = np.array([0.0, -1.5, 2.9, 0.0, 0.0, 0.0])
    assert self_contact_checker().clearance(folded) < 0.0  # Drake's geometry
    pairs = spheres.self_pairs()
    assert not _check(arm, [], Q_CLEAR, self_pairs=pairs)(folded)
    assert _check(arm, [], Q_CLEAR, self_pairs=pairs)(Q_CLEAR)
    assert _check(arm, [], Q_CLEAR)(folded)  # without the pairs: not seen


def test_self_pairs_are_drakes_non_adjacent_links(arm):
    _, spheres = arm
    names = spheres.body_names
    names = names() if callable(names) else names
    pairs = {frozenset((names[i], names[j])) for i, j in spheres.self_pairs()}
    assert pairs == self_contact_checker().body_pairs()
    assert frozenset(("upper_arm_link", "forearm_link")) not in pairs  # adjacent
    assert frozenset(("upper_arm_link", "wrist_3_link")) in pairs


def test_planner_config_errors_name_the_field():
    from hjb_drake.control.configs import validate_any_controller

    for field, value in [("latency", -0.1), ("algorithm", "bogus"), ("max_calls", 0)]:
        planner = dataclasses.replace(GlobalPlannerConfig(), **{field: value})
        with pytest.raises(ScenarioError, match=rf"controller\.planner\.{field}"):
            validate_any_controller(HjbReachConfig(planner=planner))


def test_clutter_tasks_are_clear_at_both_ends():
    config = ClutterSampling(seed=5)
    tasks = sample_clutter_tasks(config, {"sphere": 1, "clutter": 1, "crossing": 1})
    _, spheres = make_arm_model(), make_arm_spheres()
    checker = self_contact_checker()
    for task in tasks:
        for q in (task.start_q, task.goal_q):
            assert checker.clearance(q) >= config.min_self_clearance
            s = spheres.at(q, compiled=True)
            arrays = pack_obstacles([law_obstacle(o) for o in task.obstacle_configs()])
            clearance = np.min(arrays.distances(s.centers).values - s.radii)
            assert clearance >= config.endpoint_clearance
        assert np.linalg.norm(np.subtract(task.goal_q, task.start_q)) > 0
    clutter = next(t for t in tasks if t.kind == "clutter")
    assert len(clutter.obstacles) >= 3
    assert len({o["shape"] for o in clutter.obstacles}) >= 2
    crossing = next(t for t in tasks if t.kind == "crossing")
    assert np.linalg.norm(crossing.obstacles[0]["velocity"]) > 0.0


def test_planner_clearance_is_the_laws_signed_distance(arm):
    # The compiled minimum over (sphere, obstacle) pairs is the numpy
    # signed distances' minimum, for a mix of every kind.
    _, spheres = arm
    obstacles = [
        SphereObstacle(center=[0.5, 0.2, 0.6], radius=0.07),
        BoxObstacle(center=[-0.4, 0.3, 0.5], size=[0.1, 0.2, 0.15], rpy_deg=[10, 20, 30]),
        CylinderObstacle(center=[0.1, -0.6, 0.4], radius=0.05, length=0.3,
                         rpy_deg=[40, 0, 70]),
        SphereObstacle(center=[0.0, 0.5, 0.9], radius=0.05, velocity=[0.1, 0, 0]),
    ]  # fmt: skip
    arrays = pack_obstacles([law_obstacle(o) for o in obstacles])
    check = _check(arm, obstacles, Q_CLEAR, t=0.7)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-3.0, 3.0, (50, 6)):
        s = spheres.at(q, compiled=True)
        expected = np.min(arrays.distances(s.centers, 0.7).values - s.radii)
        assert check.clearance(q) == pytest.approx(expected, abs=1e-12)


def test_the_planner_names_are_ompls():
    from hjb_drake.control.baselines.rrt_kdl import OMPL_PLANNERS
    from hjb_drake.control.hybrid import PLANNERS

    assert set(PLANNERS) == set(OMPL_PLANNERS)
