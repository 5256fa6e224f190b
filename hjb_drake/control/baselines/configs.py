"""The baselines' parameters, as plain dataclasses (the scenario schema's
`controller` entries: ``controller: !AdpConfig {gain: 2.0}``).

They live apart from the controllers so the scenario schema can name them
without importing Drake systems. No ``from __future__ import annotations``:
pydrake.common.yaml reads the field types at run time.
"""

from dataclasses import dataclass, field

from hjb_drake.control import laws


@dataclass
class RrtKdlConfig:
    """Parameters of the RRT + KDL baseline (plain data)."""

    # Speed scale: the timed path lasts 1/gain as long, the feedback gains
    # grow with it (see PlannedMotionController).
    # Range: (0, 1000].
    gain: float = 1.0
    # Seed of OMPL's sampler (set as seed + 1: OMPL refuses 0) and of the
    # IK's perturbed retries.
    # Range: a whole number in [0, 2147483646].
    seed: int = 0
    # Fraction of the joint-velocity limits the timed path may use at gain 1.
    # Range: (0, 1].
    velocity_fraction: float = 0.25
    # Joint acceleration limit of the timed path at gain 1, rad/s².
    # Range: [1e-3, 1e3].
    acceleration: float = 1.0
    # Joint feedback on the path, and task-space feedback after it, at
    # gain 1, 1/s.
    # Range: [1e-3, 1e3].
    feedback_gain: float = 10.0
    # Tracking feedback K at gain 1, 1/s: u = J⁺(Ẋ_r - K e).
    # Range: [1e-3, 1e3].
    tracking_gain: float = 10.0
    # Longest piece of the timed path, rad.
    # Range: [1e-4, 1].
    path_step: float = 0.01
    # Clearance every arm sphere keeps from every obstacle sphere, m.
    # Range: [0, 1].
    clearance_margin: float = 0.02
    # Where the start (or goal) is closer than the margin, the floor rises
    # from its own clearance at this rate with joint distance, m/rad.
    # Range: [0, 10].
    endpoint_relaxation_slope: float = 0.05
    # Distance between the states checked along an edge, rad (Euclidean in
    # joint space; a sphere 1.3 m from the base moves at most 6.5 mm).
    # Range: [1e-4, 1].
    edge_resolution: float = 0.005
    # RRT-Connect's budget in state validity checks, the states checked
    # along its edges included (it stops at its first solution): counted,
    # not timed, so a plan does not depend on the machine's speed. 0: none.
    # (Table I's hardest plan took 106704, in 3.4 s on a 2-core AMD EPYC;
    # its median about 1500.)
    # Range: a whole number in [0, 1e8].
    planning_checks: int = 250_000
    # RRT-Connect's time budget, s: the search stops at whichever budget
    # runs out first (a bound for a slow machine, well beyond the checks').
    # Range: (0, 3600].
    planning_time: float = 60.0
    # Half-width added around the start and goal to the sampling box, rad
    # (clipped to the joint limits).
    # Range: [0, 6.3].
    sampling_margin: float = 1.5
    # RRT-Connect's range (longest extension), rad; 0 keeps OMPL's default.
    # Range: [0, 10].
    planner_range: float = 0.0
    # Perturbed IK retries after the first, and their std, rad.
    # Range: a whole number in [0, 1000].
    ik_attempts: int = 8
    # Range: [0, 3.2]; see `ik_attempts`.
    ik_perturbation: float = 0.3
    # A target pose change above this makes the controller plan again.
    # Range: [0, 1].
    replan_tolerance: float = 1e-6


@dataclass
class StompConfig:
    """Parameters of the STOMP baseline (plain data)."""

    # Speed scale: the timed path lasts 1/gain as long, the feedback gains
    # grow with it (see PlannedMotionController).
    # Range: (0, 1000].
    gain: float = 1.0
    # Seed of the rollouts' noise and of the IK's perturbed retries.
    # Range: a whole number in [0, 2147483646].
    seed: int = 0
    # Waypoints of the trajectory, both ends included (N).
    # Range: a whole number in [3, 1000].
    num_waypoints: int = 60
    # Noisy rollouts per iteration (K).
    # Range: a whole number in [1, 1000].
    num_rollouts: int = 20
    # Iteration cap.
    # Range: a whole number in [0, 10000].
    max_iterations: int = 150
    # Iterations always run before the convergence test.
    # Range: a whole number in [0, 10000].
    min_iterations: int = 10
    # Converged when the best total cost improved by less than this fraction
    # over the last `patience` iterations.
    # Range: [0, 1].
    relative_tolerance: float = 1e-3
    # Range: a whole number in [1, 10000]; see `relative_tolerance`.
    patience: int = 10
    # Largest standard deviation of the rollout noise, per joint, rad.
    # Range: 1 or 6 numbers, each in [0, 3.2].
    noise_std: list[float] = field(default_factory=lambda: [0.3] * 6)
    # The sensitivity h of the rollout probabilities.
    # Range: [1e-3, 1e3].
    h: float = 10.0
    # Obstacle cost: spheres closer than this margin ε pay (ε - clearance)
    # times their speed, m.
    # Range: [0, 1].
    obstacle_margin: float = 0.05
    # Weight of the obstacle cost (per m²).
    # Range: [0, 1e6].
    obstacle_weight: float = 1.0
    # Weight of the acceleration (smoothness) cost, per (rad/step²)².
    # Range: [0, 1e6].
    smoothness_weight: float = 1.0
    # Fraction of the joint-velocity limits the timed path may use at gain 1.
    # Range: (0, 1].
    velocity_fraction: float = 0.25
    # Joint acceleration limit of the timed path at gain 1, rad/s².
    # Range: [1e-3, 1e3].
    acceleration: float = 1.0
    # Joint feedback on the path, and task-space feedback after it, at
    # gain 1, 1/s.
    # Range: [1e-3, 1e3].
    feedback_gain: float = 10.0
    # Tracking feedback K at gain 1, 1/s: u = J⁺(Ẋ_r - K e).
    # Range: [1e-3, 1e3].
    tracking_gain: float = 10.0
    # Samples per waypoint interval of the spline through the optimized
    # waypoints that the time law runs on.
    # Range: a whole number in [1, 100].
    upsampling: int = 8
    # Longest piece of the timed path, rad.
    # Range: [1e-4, 1].
    path_step: float = 0.01
    # Perturbed IK retries after the first, and their std, rad.
    # Range: a whole number in [0, 1000].
    ik_attempts: int = 8
    # Range: [0, 3.2]; see `ik_attempts`.
    ik_perturbation: float = 0.3
    # A target pose change above this makes the controller plan again.
    # Range: [0, 1].
    replan_tolerance: float = 1e-6


@dataclass
class AdpConfig:
    """Parameters of the adaptive-critic baseline."""

    # Speed scale: Q = gain² diag(q_diag) and the initial critic scales with
    # gain, so the closed loop (rate about σ(J) sqrt(Q/R)) runs gain times
    # faster. The sampled loop (125 Hz) stays clean up to about gain 3; at
    # gain 4 the fast modes overshoot every tick and the command chatters.
    # Range: (0, 1000].
    gain: float = 1.0
    # diag(Q) of the running cost at gain 1: position (1/m²) then orientation.
    # Range: each in (0, 1e7].
    q_diag: list[float] = field(default_factory=lambda: [100.0] * 3 + [10.0] * 3)
    # diag(R) of the running cost, per joint (s²/rad²).
    # Range: each in [1e-3, 1e3].
    r_diag: list[float] = field(default_factory=lambda: [0.5] * 3 + [1.0] * 3)
    # The initial critic is V̂ = ½ p₀ eᵀe with p₀ = gain * initial_p: an
    # admissible (positive definite, stabilizing) start.
    # Range: (0, 1e6].
    initial_p: float = 20.0
    # Critic learning rate α, 1/s.
    # Range: [0, 1e4].
    learning_rate: float = 10.0
    # Largest α·h·(stiffness) allowed per Euler substep of the weight update.
    # Range: [1e-3, 1].
    substep_fraction: float = 0.25
    # At most this many substeps per tick.
    # Range: a whole number in [1, 10000].
    max_substeps: int = 50
    # Obstacle features ψ_o = ‖e‖² exp(-k d_o): fall-off k, 1/m.
    # Range: [1e-3, 1e3].
    obstacle_k: float = 50.0
    # Initial weight of every obstacle feature at gain 1 (scaled by gain).
    # Range: [0, 1e6].
    obstacle_initial_weight: float = 20.0
    # Damped pseudo-inverse of the tracking feed-forward J⁺Ẋ_r.
    # Range: [1e-6, 1].
    singular_value_threshold: float = laws.DEFAULT_SINGULAR_VALUE_THRESHOLD
    # Range: [1e-6, 1]; see `singular_value_threshold`.
    max_damping: float = laws.DEFAULT_MAX_DAMPING


@dataclass
class DrakeDiffIkConfig:
    """Parameters of the Drake differential-IK baseline."""

    # Scales the feedback gains: V = -gain K e + Ẋ_r, so the error decays
    # gain times faster (until a limit scales V down).
    # Range: (0, 1000].
    gain: float = 1.0
    # Feedback gain K at gain 1 on the position error, 1/s.
    # Range: [1e-3, 1e3].
    position_gain: float = 3.0
    # Feedback gain K at gain 1 on the orientation error, 1/s.
    # Range: [1e-3, 1e3].
    orientation_gain: float = 3.0
    # Symmetric joint acceleration limits, rad/s² (one per joint, or one for
    # all); empty: none. The UR10 has none of its own; 10 rad/s² is the
    # conservative value the UR MoveIt configuration uses. With them, a V
    # that turns faster than they allow leaves no v_next with J v_next = αV
    # (kNoSolutionFound: none at gain 1, 1-2 ticks per episode at gain 2).
    # Range: none, 1 or 6 numbers, each in [1e-3, 1e3].
    acceleration_limits: list[float] = field(default_factory=lambda: [10.0])
    # Whether DiffIK also keeps the joints inside the plant's position limits.
    use_position_limits: bool = True
    # DiffIK reports kStuck when its scaling α falls below this.
    # Range: [0, 1).
    stuck_scaling: float = 0.01
    # On kStuck, command DiffIK's own (feasible, scaled-down) solution instead
    # of zero (on by default, as a user of DiffIK would). With acceleration
    # limits, zero has a cost: from rest, a V so large that α < stuck_scaling
    # (a large initial error, or gain >= 4 on `regulation`) stays stuck for
    # ever, since a zero command keeps v_current at zero. Off: any status but
    # kSolutionFound commands zero.
    command_stuck_solution: bool = True
    # The v_current DiffIK's acceleration limits act on, (v_next - v_current)
    # / dt: "command", the previous tick's command (so they bound the
    # command's rate), or "measured", the estimated state's v. The two agree
    # on the kinematic plant; on the dynamic one the servo's lagging v is off
    # the ray J v = αV, and "measured" gives kNoSolutionFound (then a zero
    # command, a velocity jump) on about 4 % of the ticks of `regulation`.
    velocity_reference: str = "command"
    # Name of the plant frame the end effector is attached to (the
    # kinematics' tool offset is accounted for).
    end_effector_frame: str = "tool0"


@dataclass
class SvfClikConfig:
    # Scales the convergence rate: K = gain · feedback_rate (larger = faster,
    # proportionally, until the joint-velocity limits bind).
    # Range: (0, 1000].
    gain: float = 1.0
    # Pose feedback rate at gain 1, 1/s: the error decays as exp(−K t).
    # Range: [1e-3, 1e3].
    feedback_rate: float = 2.5
    # Shape parameter ν of the singular value filter (public code: 5..10).
    # Range: [1e-3, 100].
    filter_shape: float = 10.0
    # Filtered value h(0) = σ₀ of a zero singular value; bounds ‖J#‖ by
    # about 1/σ₀ (public code: 1e-3..5e-3).
    # Range: [1e-6, 1].
    min_singular_value: float = 5e-3
    # Influence distance d₀: obstacle pairs closer than this are active, m.
    # Range: [1e-3, 1].
    influence_distance: float = 0.15
    # Below this clearance the obstacle task has full priority; between it
    # and d₀ it blends in smoothly (so the command is continuous), m.
    # Range: [0, influence_distance).
    priority_distance: float = 0.1
    # Escape gain k_o, m/s: ḋ* = k_o (1/ρ − 1)/ρ² with ρ = d/d₀, the
    # gradient of the potential ½(1/ρ − 1)².
    # Range: [0, 10].
    escape_gain: float = 0.05
    # Cap of the escape rate ḋ*, m/s (it grows without bound as d → 0).
    # Range: [1e-3, 10].
    max_escape_speed: float = 0.5
    # Closest pairs kept per obstacle, and the least distance between the
    # centres of two spheres kept for one obstacle, m.
    # Range: a whole number in [1, 100].
    max_pairs_per_obstacle: int = 2
    # Range: [0, 1]; see `max_pairs_per_obstacle`.
    min_pair_separation: float = 0.1
    # Singular values of the obstacle rows below this count as zero when the
    # null space of the obstacle task is taken (unfiltered), m/rad.
    # Range: [1e-12, 1].
    rank_tolerance: float = 1e-6


@dataclass
class RnnConfig:
    # Scales the convergence rate: K = gain · feedback_rate (larger = faster,
    # proportionally, until the joint-velocity limits bind).
    # Range: (0, 1000].
    gain: float = 1.0
    # Pose feedback rate at gain 1, 1/s.
    # Range: [1e-3, 1e3].
    feedback_rate: float = 2.5
    # Weight w of the pose task's least-squares cost against ½uᵀu: heavy, so
    # the pose task is met (damping ~ 1/sqrt(w)) unless an obstacle bends it.
    # Range: [1e-6, 1e8].
    task_weight: float = 1e4
    # Obstacle pairs with clearance below this get a constraint, m.
    # Range: [1e-3, 1].
    influence_distance: float = 0.15
    # Safety clearance d_s the constraints keep, m.
    # Range: [0, influence_distance).
    safety_distance: float = 0.02
    # Obstacle gain k_o, 1/s: ḋ_j >= −k_o (d_j − d_s).
    # Range: [0, 1e3].
    obstacle_gain: float = 5.0
    # The escape rate asked for when d_j < d_s is capped at this, m/s.
    # Range: [1e-3, 10].
    max_escape_speed: float = 0.1
    # Joint-limit gain k_l, 1/s, of the joint box.
    # Range: [1e-3, 1e3].
    limit_gain: float = 5.0
    # Closest pairs kept per obstacle, and the least distance between the
    # centres of two spheres kept for one obstacle, m.
    # Range: a whole number in [1, 100].
    max_pairs_per_obstacle: int = 3
    # Range: [0, 1]; see `max_pairs_per_obstacle`.
    min_pair_separation: float = 0.1
    # Euler substeps of the network per tick (an upper bound: it stops once
    # it is at equilibrium to `network_tolerance`). Measured: warm-started on
    # regulation_obstacle it settles in <= ~200 substeps at gain 1 (< 1000
    # at gain 3); cold, with an obstacle row and joint bounds active at
    # once, in up to ~2600.
    # Range: a whole number in [1, 100000].
    substeps: int = 3000
    # Network time constant ε, s; the Euler step is h = period / substeps
    # (the normalized network is stable for h/ε <= 1; larger is capped).
    # Range: [1e-9, 1].
    time_constant: float = 0.008 / 3000
    # Equilibrium tolerance of the network (its normalized KKT residual).
    # Range: [1e-15, 1].
    network_tolerance: float = 1e-9


@dataclass
class DrakeDiffIkCollisionConfig:
    """Parameters of the Drake differential-IK-with-collision baseline
    (``hjb_drake.control.baselines.drake_diffik_collision``)."""

    # Scales the feedback gains: V = -gain K e + Ẋ_r.
    # Range: (0, 1000].
    gain: float = 1.0
    # Feedback gain K at gain 1 on the position error, 1/s.
    # Range: [1e-3, 1e3].
    position_gain: float = 3.0
    # Feedback gain K at gain 1 on the orientation error, 1/s.
    # Range: [1e-3, 1e3].
    orientation_gain: float = 3.0
    # Symmetric joint acceleration limits, rad/s² (one per joint, or one for
    # all), applied as a clip of the command's change after Drake's solve
    # (Drake's system has no acceleration ingredient); empty (the default):
    # none. A clip breaks the collision constraint (the clipped command keeps
    # moving into an obstacle the solve brakes for; measured: 30 % of the
    # midway-sphere tasks collide at 10 rad/s²), so it is off.
    # Range: none, 1 or 6 numbers, each in [1e-3, 1e3].
    acceleration_limits: list[float] = field(default_factory=list)
    # ϕ_s: the clearance the collision rows keep, m.
    # Range: [0, influence_distance).
    safety_distance: float = 0.01
    # Robot pairs (arm-obstacle and arm-arm) farther than this get no row, m.
    # Range: [1e-3, 1].
    influence_distance: float = 0.1
    # The Δt Drake's collision row uses, s: ϕ̇ >= -(ϕ - ϕ_s) / horizon.
    # 0: the control period (Drake's own use; see the module docstring).
    # Range: 0 or [1e-3, 10].
    collision_horizon: float = 0.1
    # Weight G of Drake's least-squares task cost.
    # Range: [1e-6, 1e6].
    cartesian_qp_weight: float = 1.0
    # JointVelocityLimitConstraint: the velocity limit toward a position
    # limit is zero within min_margin of it and full beyond
    # influence_margin, rad.
    # Range: [0, joint_limit_influence_margin).
    joint_limit_min_margin: float = 0.01
    # Range: [1e-3, 3.2]; see `joint_limit_min_margin`.
    joint_limit_influence_margin: float = 0.1
    # Name of the plant frame the end effector is attached to (the
    # kinematics' tool offset is accounted for).
    end_effector_frame: str = "tool0"
    # Drake's QP (OSQP) prints "Polishing not needed ..." to the C stdout at
    # most ticks; when set, file descriptor 1 is pointed at /dev/null around
    # the solve (single-threaded use only: other output then is lost too).
    silence_solver_output: bool = True
