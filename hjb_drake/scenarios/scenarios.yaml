# The paper's experiments as hjb-drake scenarios (see hjb_drake/scenario.py
# for every field). Load one with
#   load_scenario("scenarios.yaml", "regulation")
# or run it with
#   python examples/run_regulation.py --scenario NAME
#
# Poses are in the UR10 base frame W, metres; quaternion_xyzw reads the paper's
# numbers in (x, y, z, w) order.

# Case I without obstacles (paper section V-B1).
regulation: &regulation
  name: regulation
  description: Case I, fixed target pose, no obstacles (paper V-B1)
  plant: {driver: !VelocityServoDriver {}}
  # hjb_reach: the closed-form law that reaches every reachable goal (the
  # paper's own law as written: controller: !HjbConfig {}).
  controller: !HjbReachConfig {}
  start:
    pose:
      position: [-0.7, 0.3, 0.65]
      quaternion_xyzw: [-0.500, 0.512, 0.500, 0.487]
  target: !FixedTarget
    pose:
      position: [-0.5, 0.5, 0.2]
      quaternion_xyzw: [-0.500, 0.512, 0.500, 0.487]
  duration: 5.0

# Case I with an obstacle (paper section V-B2): the paper's start pose and
# obstacle (w = 5, k = 50). The paper's target, [0, 0.1, 0.4] m with the start
# orientation, lies inside the UR10's unreachable inner cylinder around the
# base axis (best IK residual 0.075: 74 mm and 0.8 deg away; see
# regulation_obstacle_paper_target). It would not put the obstacle midway
# either (9.8 cm off the start-goal line); [0, -0.1, 0.4] would, exactly, but
# is unreachable too (residual 0.053). The substitute, [-0.05, -0.2, 0.4] m
# with the same orientation, is reachable with the obstacle 5.2 cm from the
# straight start-goal line at 56 % of the way: the paper's "obstacle placed
# midway". It was picked from a 5 cm grid of reachable targets as the one
# closest to midway on which the paper's law converges in both plant modes.
regulation_obstacle: &regulation_obstacle
  <<: *regulation
  name: regulation_obstacle
  description: Case I with the paper's obstacle, reachable substitute target
  controller: !HjbReachConfig {}
  start:
    pose:
      position: [-0.25, -0.25, 0.1]
      quaternion_xyzw: [-0.053, 0.034, 0.704, 0.707]
  target: !FixedTarget
    pose:
      position: [-0.05, -0.2, 0.4]
      quaternion_xyzw: [-0.053, 0.034, 0.704, 0.707]
  obstacles:
    - name: sphere
      center: [-0.125, -0.175, 0.25]
      radius: 0.05
  collision_cost: {w: 5.0, k: 50.0}
  # The paper's start already has the upper arm 0.5 mm inside the sphere
  # (its collision-sphere cover; 0.9 mm with the exact geometry), and the
  # IK configuration of the target the wrist_1 link 4.6 mm inside: preflight
  # refuses both by default, so this case says it knows.
  allow_start_in_collision: true
  allow_target_in_collision: true

# The paper's own obstacle-case target, which the UR10 cannot reach. Loading
# works; running it is refused unless allow_unreachable_target is true, as
# here: the arm then stops at the closest pose it can reach.
regulation_obstacle_paper_target:
  <<: *regulation_obstacle
  name: regulation_obstacle_paper_target
  description: Case I with obstacle, the paper's (unreachable) target
  target: !FixedTarget
    pose:
      position: [0.0, 0.1, 0.4]
      quaternion_xyzw: [-0.053, 0.034, 0.704, 0.707]
  allow_unreachable_target: true

# Case II (paper section V-C): a circle of radius 0.2 m centred at
# [-0.8, 0, 0.5] m at 1.5 rad/s. The paper gives neither the circle's plane
# nor the tool orientation. Here the circle is horizontal (normal +z) and the
# tool points straight down (roll 180 deg): along it the smallest singular
# value of J stays above 0.25. With the Case I orientation the circle passes
# within 0.014 of a singularity and the feed-forward J+ Xdot_r saturates.
# The arm starts at the circle's centre (0.2 m from the target), elbow up.
tracking_circle:
  <<: *regulation
  name: tracking_circle
  description: Case II, circle r = 0.2 m at 1.5 rad/s, tool pointing down
  start:
    pose:
      position: [-0.8, 0.0, 0.5]
      rpy_deg: [180.0, 0.0, 0.0]
  target: !CircularTarget
    center: [-0.8, 0.0, 0.5]
    radius: 0.2
    angular_speed: 1.5
    normal: [0.0, 0.0, 1.0]
    phase: 0.0
    rpy_deg: [180.0, 0.0, 0.0]
  duration: 6.0

# Case I with the obstacle, goal moved so the goal pose itself is clear of
# the sphere: in regulation_obstacle every IK branch of the goal leaves the
# arm's collision spheres at most 0.35 cm from it (the wrist rests inside
# it), so no controller can both converge and stay clear there. Here the
# target is [0, -0.3, 0.45] m (12 cm from regulation_obstacle's).
regulation_obstacle_clear_goal:
  <<: *regulation_obstacle
  name: regulation_obstacle_clear_goal
  description: Case I with the paper's obstacle, a goal clear of it
  target: !FixedTarget
    pose:
      position: [0.0, -0.3, 0.45]
      quaternion_xyzw: [-0.053, 0.034, 0.704, 0.707]
  duration: 6.0

# Case I while an obstacle moves on a script (timed waypoints): a sphere
# comes in across the arm's way, waits on it from 0.8 s to 1.6 s, and leaves.
# The law's cost, the clearance and the replay all take it where the script
# puts it (hjb_drake/geometry/motion.py); offsets with `center` left at the
# origin are positions in W.
regulation_scripted_obstacle:
  <<: *regulation
  name: regulation_scripted_obstacle
  description: Case I while a sphere crosses the arm's way on timed waypoints
  obstacles:
    - name: crossing
      radius: 0.05
      waypoints:
        - {time: 0.0, offset: [-0.45, 0.75, 0.45]}
        - {time: 0.8, offset: [-0.6, 0.42, 0.45]}
        - {time: 1.6, offset: [-0.6, 0.42, 0.45]}
        - {time: 2.4, offset: [-0.75, 0.05, 0.4]}
  collision_cost: {w: 5.0, k: 50.0}
