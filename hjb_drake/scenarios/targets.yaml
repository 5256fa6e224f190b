# Moving targets beyond the paper's circle: its Fig. 2 ellipse, and timed
# waypoints. Run one with
#   hjb-drake run targets.yaml:tracking_ellipse
# Poses are in the UR10 base frame W, metres (see scenarios.yaml).

# Fig. 2 (k-o) of the paper tracks "a time varying elliptical trajectory"
# without giving it. This one has Case II's centre and speed (the circle of
# section V-C: [-0.8, 0, 0.5] m, 1.5 rad/s, the paper's "omega > 1 rad/s"
# range), the circle's 0.2 m as its first semi-axis and 0.12 m as its
# second, horizontal, the tool pointing straight down (as tracking_circle,
# and for the same reason: the smallest singular value of J stays well
# away from zero). The arm starts at the centre, 0.2 m from the target.
tracking_ellipse: &tracking_ellipse
  name: tracking_ellipse
  description: Fig. 2 (k-o) ellipse, semi-axes 0.2 and 0.12 m at 1.5 rad/s
  plant: {driver: !VelocityServoDriver {}}
  controller: !HjbReachConfig {}
  start:
    pose:
      position: [-0.8, 0.0, 0.5]
      rpy_deg: [180.0, 0.0, 0.0]
  target: !EllipticalTarget
    center: [-0.8, 0.0, 0.5]
    semi_axes: [0.2, 0.12]
    angular_speed: 1.5
    normal: [0.0, 0.0, 1.0]
    phase: 0.0
    rpy_deg: [180.0, 0.0, 0.0]
  duration: 6.0

# The same ellipse "time varying" in its shape and place: the centre rises
# 2 cm/s and the second semi-axis grows 1 cm/s.
tracking_ellipse_drifting:
  <<: *tracking_ellipse
  name: tracking_ellipse_drifting
  description: the Fig. 2 ellipse, its centre rising and its second axis growing
  target: !EllipticalTarget
    center: [-0.8, 0.0, 0.5]
    semi_axes: [0.2, 0.12]
    angular_speed: 1.5
    normal: [0.0, 0.0, 1.0]
    center_velocity: [0.0, 0.0, 0.02]
    semi_axes_rate: [0.0, 0.01]
    rpy_deg: [180.0, 0.0, 0.0]

# Timed waypoints: the target passes each pose at its time (a cubic spline
# in position, an eased slerp in orientation), holding the first pose before
# 0.5 s and the last after 4.5 s.
tracking_waypoints:
  <<: *tracking_ellipse
  name: tracking_waypoints
  description: timed waypoints through Drake's PiecewisePose
  target: !TrajectoryTarget
    waypoints:
      - {time: 0.5, position: [-0.8, 0.0, 0.5], rpy_deg: [180.0, 0.0, 0.0]}
      - {time: 2.0, position: [-0.7, 0.15, 0.45], rpy_deg: [180.0, 0.0, 30.0]}
      - {time: 3.0, position: [-0.6, 0.0, 0.35], rpy_deg: [165.0, 0.0, 0.0]}
      - {time: 4.5, position: [-0.75, -0.15, 0.5], rpy_deg: [180.0, 0.0, -20.0]}
  duration: 6.0
